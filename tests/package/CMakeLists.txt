# Build the Debian package of this build (cpack -G DEB), unpack it into a scratch root and check
# its control fields, its files, its dependencies against the binary's NEEDED entries, the
# packaged osteon and the systemd unit, and build the find_package consumer against it.
# Host-only (label host): it needs dpkg on the build machine and runs the packaged binary; the
# cross packages are checked by .ci/package.
if(NOT CMAKE_CROSSCOMPILING)
  find_program(OSTEON_DPKG_DEB dpkg-deb)
  find_program(OSTEON_DPKG dpkg)
  find_program(OSTEON_READELF NAMES readelf ${CMAKE_READELF})
  find_program(OSTEON_SYSTEMD_ANALYZE systemd-analyze)
  if(OSTEON_DPKG_DEB AND OSTEON_DPKG AND OSTEON_READELF)
    add_test(NAME osteon_deb_package
      COMMAND ${CMAKE_COMMAND}
        -DBUILD_DIR=${PROJECT_BINARY_DIR}
        -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
        -DCPACK=${CMAKE_CPACK_COMMAND}
        -DDPKG=${OSTEON_DPKG}
        -DDPKG_DEB=${OSTEON_DPKG_DEB}
        -DREADELF=${OSTEON_READELF}
        -DSYSTEMD_ANALYZE=${OSTEON_SYSTEMD_ANALYZE}
        -DVERSION=${PROJECT_VERSION}
        -DARCH=${OSTEON_DEB_ARCHITECTURE}
        -DTRIPLET=${CMAKE_LIBRARY_ARCHITECTURE}
        -DCONSUMER_DIR=${PROJECT_SOURCE_DIR}/tests/consumer/project
        -DGENERATOR=${CMAKE_GENERATOR}
        "-DSANITIZE=${OSTEON_SANITIZE}"
        -P ${CMAKE_CURRENT_SOURCE_DIR}/run_package.cmake)
    set_tests_properties(osteon_deb_package PROPERTIES LABELS "host" TIMEOUT 600)
  else()
    message(STATUS "osteon_deb_package test not added: dpkg, dpkg-deb or readelf missing")
  endif()
endif()
