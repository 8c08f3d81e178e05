cmake_minimum_required(VERSION 3.25)
project(osteon_consumer LANGUAGES CXX)
find_package(osteon CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE osteon::rt_core osteon::anatomy osteon::drivers osteon::hil_mocks
  osteon::outputs osteon::client)
