# Install osteon into a scratch prefix and build a tiny consumer against it with
# find_package(osteon CONFIG): proves the install + export rules. Host-only (label host).
if(NOT CMAKE_CROSSCOMPILING)
  # A sanitized build installs sanitized static libraries: the consumer must link the runtimes.
  list(JOIN OSTEON_SANITIZE "," _osteon_consumer_san)
  add_test(NAME osteon_install_consumer
    COMMAND ${CMAKE_COMMAND}
      -DBUILD_DIR=${PROJECT_BINARY_DIR}
      -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/project
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
      -DGENERATOR=${CMAKE_GENERATOR}
      "-DSANITIZE=${OSTEON_SANITIZE}"
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
  set_tests_properties(osteon_install_consumer PROPERTIES LABELS "host" TIMEOUT 300)
endif()
