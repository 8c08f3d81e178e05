# ctest -R osteon_deb_package: cpack -G DEB, then check the package (tests/package/CMakeLists.txt).
function(run out_var)  # run(OUT_VAR cmd...): run a command, fail the test if it fails, return stdout
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc)
    list(JOIN ARGN " " cmd)
    message(FATAL_ERROR "`${cmd}` failed (${rc}):\n${out}\n${err}")
  endif()
  set(${out_var} "${out}" PARENT_SCOPE)
endfunction()
function(check cond_text)
  if(NOT ${ARGN})
    message(FATAL_ERROR "package check failed: ${cond_text}")
  endif()
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})

# 1. Build the package into the scratch folder (CPACK_PACKAGE_DIRECTORY via -B).
execute_process(COMMAND ${CPACK} --config ${BUILD_DIR}/CPackConfig.cmake -G DEB -B ${WORK_DIR}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc)
  message(FATAL_ERROR "cpack failed (${rc}):\n${out}\n${err}")
endif()
set(deb ${WORK_DIR}/osteon_${VERSION}_${ARCH}.deb)
if(NOT EXISTS ${deb})
  file(GLOB made ${WORK_DIR}/*.deb)
  message(FATAL_ERROR "expected ${deb}, cpack made: ${made}\n${out}")
endif()
file(SIZE ${deb} deb_size)
message(STATUS "package: ${deb} (${deb_size} bytes)")

# 2. Control fields.
run(info ${DPKG_DEB} -I ${deb})
message(STATUS "dpkg-deb -I:\n${info}")
foreach(field "Package: osteon" "Version: ${VERSION}" "Architecture: ${ARCH}" "Maintainer: " "Description: ")
  string(FIND "${info}" "\n ${field}" at)
  check("control field `${field}`" at GREATER -1)
endforeach()
string(REGEX MATCH "\n Depends: ([^\n]*)" _ "${info}")
set(depends "${CMAKE_MATCH_1}")
check("a Depends field" depends)
string(REPLACE ", " ";" depends_names "${depends}")
list(TRANSFORM depends_names REPLACE " .*" "")   # package names without version constraints

# 3. Files.
run(listing ${DPKG_DEB} -c ${deb})
message(STATUS "dpkg-deb -c:\n${listing}")
set(root ${WORK_DIR}/root)
run(_ ${DPKG} -x ${deb} ${root})
foreach(f usr/bin/osteon
          lib/systemd/system/osteon.service
          usr/include/osteon/rt_core/step.hpp
          usr/include/osteon/anatomy/frames.hpp
          usr/include/osteon/drivers/transport.hpp
          usr/lib/libosteon_rt_core.a
          usr/include/osteon/bridge/pipeline.hpp
          usr/include/osteon/bridge/snapshot.hpp
          usr/lib/libosteon_bridge.a
          usr/include/osteon/hil_mocks/mock_mannequin_transports.hpp
          usr/lib/libosteon_hil_mocks.a
          usr/share/osteon/examples/embed/CMakeLists.txt
          usr/lib/cmake/osteon/osteonConfig.cmake
          usr/lib/cmake/osteon/osteonConfigVersion.cmake
          usr/lib/cmake/osteon/osteonTargets.cmake
          usr/share/osteon/examples/can-mannequin.toml
          usr/share/osteon/examples/demo-mannequin.toml
          usr/share/osteon/web/index.html usr/share/osteon/web/app.js usr/share/osteon/web/view3d.js
          usr/share/osteon/web/style.css
          usr/include/osteon/registration/register.hpp usr/lib/libosteon_registration.a
          usr/share/osteon/template/template.json usr/share/osteon/template/femur_r.obj
          usr/share/osteon/template/CREDITS.md)
  check("${f} in the package" EXISTS ${root}/${f})
endforeach()
if(EXISTS ${root}/etc)
  message(FATAL_ERROR "package check failed: the package installs into /etc (none meant: no conffiles)")
endif()

# 4. Depends covers every library the packaged osteon needs (the build machine's dpkg database
#    names the owner of each NEEDED soname; sanitizer runtimes of a sanitizer build excepted).
run(dyn ${READELF} -d ${root}/usr/bin/osteon)
string(REGEX MATCHALL "Shared library: \\[[^]]+\\]" needed "${dyn}")
set(sonames "")
foreach(n IN LISTS needed)
  string(REGEX REPLACE "Shared library: \\[([^]]+)\\]" "\\1" so "${n}")
  list(APPEND sonames ${so})
  if(SANITIZE AND so MATCHES "^lib(a|ub|t|l)san")
    continue()
  endif()
  set(owner "")
  foreach(dir /usr/lib/${TRIPLET} /lib/${TRIPLET} /usr/lib /lib64 /lib)
    execute_process(COMMAND ${DPKG} -S ${dir}/${so} RESULT_VARIABLE rc OUTPUT_VARIABLE o ERROR_QUIET)
    if(rc EQUAL 0)
      string(REGEX REPLACE "^([^:,]+).*" "\\1" owner "${o}")
      break()
    endif()
  endforeach()
  check("${so}: owning package found (dpkg -S)" owner)
  list(FIND depends_names "${owner}" at)
  check("${so} (package ${owner}) in Depends: ${depends}" at GREATER -1)
endforeach()
message(STATUS "NEEDED: ${sonames}; all covered by Depends")

# 5. The packaged daemon runs (check validates a config without touching hardware).
run(out ${root}/usr/bin/osteon check ${root}/usr/share/osteon/examples/can-mannequin.toml)
message(STATUS "packaged osteon check: ${out}")

# 6. The unit: keys by text always, systemd-analyze verify where the build machine has it.
file(READ ${root}/lib/systemd/system/osteon.service unit)
foreach(line "ExecStart=/usr/bin/osteon run /etc/osteon/mannequin.toml"
             "ExecReload=/bin/kill -HUP $MAINPID" "Restart=on-failure" "DynamicUser=yes"
             "AmbientCapabilities=CAP_SYS_NICE CAP_IPC_LOCK" "CapabilityBoundingSet=CAP_SYS_NICE CAP_IPC_LOCK"
             "LimitRTPRIO=99" "LimitMEMLOCK=infinity" "NoNewPrivileges=yes" "ProtectSystem=strict"
             "ProtectHome=yes" "PrivateTmp=yes" "StateDirectory=osteon" "ConfigurationDirectory=osteon"
             "Type=notify" "WatchdogSec=5s" "WantedBy=multi-user.target")
  string(FIND "${unit}" "\n${line}" at)
  check("unit line `${line}`" at GREATER -1)
endforeach()
if(SYSTEMD_ANALYZE)
  # verify checks that ExecStart/ExecReload are executables under --root: /bin/kill comes from
  # the board's procps, not from this package, so the scratch root gets a copy of the host's (a
  # symbolic link would resolve inside the root, onto itself).
  file(MAKE_DIRECTORY ${root}/bin)
  file(REAL_PATH /bin/kill host_kill)
  file(COPY_FILE ${host_kill} ${root}/bin/kill)
  execute_process(COMMAND ${SYSTEMD_ANALYZE} verify --root=${root} --man=no --recursive-errors=no
                          /lib/systemd/system/osteon.service
    RESULT_VARIABLE rc OUTPUT_VARIABLE o ERROR_VARIABLE e)
  if(rc OR NOT e STREQUAL "")
    message(FATAL_ERROR "systemd-analyze verify failed (${rc}):\n${o}\n${e}")
  endif()
  message(STATUS "systemd-analyze verify: clean")
else()
  message(STATUS "systemd-analyze not found: the unit was checked by text only")
endif()

# 7. The packaged (debug-stripped) static libraries and CMake config still build a consumer:
#    tests/consumer/project against the unpacked root's /usr.
set(extra "")
if(SANITIZE)
  string(REPLACE ";" "," san "${SANITIZE}")
  list(APPEND extra "-DCMAKE_CXX_FLAGS=-fsanitize=${san}" "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=${san}")
endif()
run(_ ${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/consumer -G ${GENERATOR}
  -DCMAKE_PREFIX_PATH=${root}/usr -DCMAKE_BUILD_TYPE=Release ${extra})
run(_ ${CMAKE_COMMAND} --build ${WORK_DIR}/consumer)
run(out ${WORK_DIR}/consumer/consumer)
message(STATUS "consumer of the packaged libraries said: ${out}")
