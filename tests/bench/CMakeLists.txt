find_package(benchmark CONFIG REQUIRED)
add_executable(osteon_frames_bench frames_bench.cpp)
target_link_libraries(osteon_frames_bench PRIVATE osteon::anatomy benchmark::benchmark fmt::fmt)
osteon_target_warnings(osteon_frames_bench)

add_executable(osteon_step_bench step_bench.cpp)
target_link_libraries(osteon_step_bench PRIVATE osteon::rt_core osteon::anatomy benchmark::benchmark GTest::gtest)
osteon_target_warnings(osteon_step_bench)

add_executable(osteon_decode_bench decode_bench.cpp)
target_link_libraries(osteon_decode_bench PRIVATE osteon::firmware_bridge benchmark::benchmark)
target_compile_definitions(osteon_decode_bench PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
osteon_target_warnings(osteon_decode_bench)

add_executable(osteon_registration_bench registration_bench.cpp)
target_link_libraries(osteon_registration_bench PRIVATE osteon::registration osteon_synthetic_patient benchmark::benchmark)
target_compile_definitions(osteon_registration_bench PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
osteon_target_warnings(osteon_registration_bench)
