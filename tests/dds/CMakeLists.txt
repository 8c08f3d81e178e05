# The DDS output end to end (README, "DDS"): labels dds and host (native dev build only: the
# cross presets do not build them, asan-ubsan leaves label dds out). Each test process runs in a
# network namespace of its own (root), with the loopback-only Cyclone config.
add_executable(osteon_dds_tf_probe tf_probe.c)  # C, ROS 2's IDL only: the independent subscriber
set_target_properties(osteon_dds_tf_probe PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_link_libraries(osteon_dds_tf_probe PRIVATE osteon_ros_tf_types CycloneDDS::ddsc)
osteon_target_c_warnings(osteon_dds_tf_probe)

# dds_output_test.cpp: the output's thread in process (DdsOutputThread.*, the TSan stage's).
add_executable(osteon_dds_tests dds_test.cpp dds_output_test.cpp)
target_link_libraries(osteon_dds_tests PRIVATE osteon::dds osteon::bridge osteon::hil_mocks osteon_dds_types
  CycloneDDS::ddsc GTest::gtest)
target_compile_definitions(osteon_dds_tests PRIVATE OSTEON_EXE="$<TARGET_FILE:osteon>"
  TF_PROBE="$<TARGET_FILE:osteon_dds_tf_probe>" OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
osteon_target_warnings(osteon_dds_tests)
add_dependencies(osteon_dds_tests osteon osteon_dds_tf_probe)
gtest_discover_tests(osteon_dds_tests PROPERTIES TIMEOUT 120 DISCOVERY_TIMEOUT 60)
# Two labels: gtest_discover_tests flattens a list-valued property (LABELS "dds;host" became
# LABELS dds and a property named host), so the labels are set by a script ctest includes after
# the discovered tests (osteon_dds_tests_TESTS is the list the discovery writes).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/dds_labels.cmake
  "set_tests_properties(\${osteon_dds_tests_TESTS} PROPERTIES LABELS \"dds;host\")\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/dds_labels.cmake)

# The measurement (README, "DDS: measured"): a documented command, not a test; not built by
# default (EXCLUDE_FROM_ALL: CI builds nothing it does not run).
add_executable(osteon_dds_bench EXCLUDE_FROM_ALL dds_bench.cpp)
target_link_libraries(osteon_dds_bench PRIVATE osteon::dds osteon::outputs osteon::rt_core osteon::anatomy GTest::gtest)
target_compile_definitions(osteon_dds_bench PRIVATE TF_PROBE="$<TARGET_FILE:osteon_dds_tf_probe>"
  OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
osteon_target_warnings(osteon_dds_bench)
add_dependencies(osteon_dds_bench osteon_dds_tf_probe)
