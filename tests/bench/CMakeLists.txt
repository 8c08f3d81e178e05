find_package(benchmark CONFIG REQUIRED)
add_executable(osteon_frames_bench frames_bench.cpp)
target_link_libraries(osteon_frames_bench PRIVATE osteon::anatomy benchmark::benchmark fmt::fmt)
osteon_target_warnings(osteon_frames_bench)
