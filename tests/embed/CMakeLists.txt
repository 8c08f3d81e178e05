# examples/embed against the dev build installed into a scratch prefix (only that prefix on
# CMAKE_PREFIX_PATH): it must configure, build, run the demo in process through the embedding
# API, and write pose lines that a reader outside the project (check_poses.py, Debian's
# python3) finds rigid and moving. Host-only (label host).
if(NOT CMAKE_CROSSCOMPILING AND OSTEON_BUILD_APPS)
  find_program(OSTEON_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
  list(JOIN OSTEON_SANITIZE "," _osteon_embed_san)
  add_test(NAME osteon_embed_example
    COMMAND ${CMAKE_COMMAND}
      -DBUILD_DIR=${PROJECT_BINARY_DIR}
      -DSOURCE_DIR=${PROJECT_SOURCE_DIR}/examples/embed
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
      -DGENERATOR=${CMAKE_GENERATOR}
      -DPYTHON=${OSTEON_PYTHON3}
      -DCHECK=${CMAKE_CURRENT_SOURCE_DIR}/check_poses.py
      "-DSANITIZE=${_osteon_embed_san}"
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_embed.cmake)
  set_tests_properties(osteon_embed_example PROPERTIES LABELS "host" TIMEOUT 600
    RESOURCE_LOCK osteon_install_prefix)
endif()
