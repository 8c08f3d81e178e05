# A whole synthetic patient (all the template's parts) through `osteon register` and
# `osteon export`, then the Khronos glTF-Validator on the .glb (label host: needs node and npm).
# The validator is the one tests/viz/run_validator.cmake pins and installs (same cache).
#   cmake -DOSTEON=... -DMAKE_PATIENT=... -DTEMPLATE=... -DVIZ_DIR=tests/viz -DWORK_DIR=...
#         [-DMIN_VERTICES=1500] [-DNPM_CACHE=...] -P run_register_validator.cmake
if(NOT MIN_VERTICES)
  set(MIN_VERTICES 1500)
endif()
file(READ "${VIZ_DIR}/run_validator.cmake" viz_script)
string(REGEX MATCH "set\\(version ([^)]+)\\)" _ "${viz_script}")
set(version "${CMAKE_MATCH_1}")
if(NOT NPM_CACHE)
  if(DEFINED ENV{HOME})
    set(NPM_CACHE "$ENV{HOME}/.cache/osteon-npm")
  else()
    set(NPM_CACHE "/tmp/osteon-npm")
  endif()
endif()
find_program(NODE node)
find_program(NPM npm)
if(NOT NODE OR NOT NPM)
  message(FATAL_ERROR "glTF validation needs node and npm (Debian: apt-get install nodejs npm; "
                      "bash .ci/install-deps installs them)")
endif()
set(pkg "${NPM_CACHE}/node_modules/gltf-validator/package.json")
set(installed "")
if(EXISTS "${pkg}")
  file(READ "${pkg}" json)
  string(JSON installed ERROR_VARIABLE ignored GET "${json}" version)
endif()
if(NOT installed STREQUAL version)
  file(MAKE_DIRECTORY "${NPM_CACHE}")
  message(STATUS "installing gltf-validator@${version} into ${NPM_CACHE}")
  execute_process(COMMAND ${NPM} install --prefix "${NPM_CACHE}" --no-audit --no-fund --no-save
                          "gltf-validator@${version}"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 300)
  if(NOT rc EQUAL 0 OR NOT EXISTS "${pkg}")
    message(FATAL_ERROR "npm could not install gltf-validator@${version} into ${NPM_CACHE} "
                        "(is the npm registry reachable?): ${rc}\n${err}")
  endif()
endif()

file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}/scan")
execute_process(COMMAND ${MAKE_PATIENT} ${TEMPLATE} "${WORK_DIR}/scan" ${MIN_VERTICES}
                RESULT_VARIABLE rc OUTPUT_VARIABLE listing ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${MAKE_PATIENT} failed (${rc}): ${err}")
endif()
file(GLOB meshes "${WORK_DIR}/scan/*.ply")
list(LENGTH meshes n)
message(STATUS "patient: ${n} meshes")
execute_process(COMMAND ${OSTEON} register -q --template ${TEMPLATE} ${meshes}
                        -o "${WORK_DIR}/patient.json" --report "${WORK_DIR}/report.json"
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "osteon register failed (${rc}): ${err}")
endif()
set(glb "${WORK_DIR}/patient.glb")
execute_process(COMMAND ${OSTEON} export "${WORK_DIR}/patient.json" -q -o "${glb}"
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "osteon export of the registered patient failed (${rc}): ${err}")
endif()
execute_process(COMMAND ${NODE} "${VIZ_DIR}/validate.mjs" "${NPM_CACHE}" "${glb}" RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "glTF-Validator found errors (or could not run): ${rc}")
endif()
