find_package(benchmark CONFIG REQUIRED)
add_executable(osteon_frames_bench frames_bench.cpp)
target_link_libraries(osteon_frames_bench PRIVATE osteon::anatomy benchmark::benchmark fmt::fmt)
osteon_target_warnings(osteon_frames_bench)

add_executable(osteon_step_bench step_bench.cpp)
target_link_libraries(osteon_step_bench PRIVATE osteon::rt_core osteon::anatomy benchmark::benchmark GTest::gtest)
osteon_target_warnings(osteon_step_bench)
