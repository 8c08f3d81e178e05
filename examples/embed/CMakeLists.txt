# osteon inside a simulator's own process: a standalone project against an installed osteon
# (find_package(osteon CONFIG)), running the built-in demo mannequin in process through the
# embedding API (osteon/bridge/pipeline.hpp). Build it against an install prefix:
#   cmake -S examples/embed -B build/embed -DCMAKE_PREFIX_PATH=/path/to/prefix && cmake --build build/embed
cmake_minimum_required(VERSION 3.25)
project(osteon_embed_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(osteon CONFIG REQUIRED)
add_executable(osteon-embed-example main.cpp)
# osteon::bridge: the pipeline; osteon::hil_mocks: the demo mannequin (a transport factory).
target_link_libraries(osteon-embed-example PRIVATE osteon::bridge osteon::hil_mocks)
