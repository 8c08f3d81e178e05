cmake_minimum_required(VERSION 3.25)
project(osteon VERSION 0.1.0
  DESCRIPTION "Real-time virtual patient skeleton driven by a physical mannequin"
  LANGUAGES C CXX)  # C: the osteon_client library (osteon::client) and its C test

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(OSTEON_BUILD_TESTS "Build the unit tests" ON)
option(OSTEON_BUILD_BENCHMARKS "Build the benchmarks (Google Benchmark)" ON)
option(OSTEON_BUILD_APPS "Build the osteon executable" ON)
option(OSTEON_WARNINGS_AS_ERRORS "Treat compiler warnings as errors (dev and CI presets)" OFF)
option(OSTEON_BUILD_FUZZERS "Build the libFuzzer targets (clang; the fuzz preset)" OFF)
option(OSTEON_SANITIZE "Semicolon list of sanitizers to enable (address;undefined, thread)" "")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(OsteonWarnings)
include(OsteonSanitizers)

# Every dependency comes from Debian 12's archive (see README, "Dependencies").
find_package(glm CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(fmt CONFIG REQUIRED)
find_package(tinyobjloader CONFIG REQUIRED)
find_package(assimp CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
# toml++: through pkg-config, whose search path a cross toolchain file points at the target
# (Debian's tomlplusplusConfig.cmake hard-codes the x86_64 library path).
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
# tinygltf: its header only (viz/ compiles the implementation; see viz/CMakeLists.txt).
find_path(TINYGLTF_INCLUDE_DIR tiny_gltf.h REQUIRED)
if(OSTEON_BUILD_APPS)
  find_package(CLI11 CONFIG REQUIRED)
endif()
# OpenIGTLink (libopenigtlink-dev): ON by default for native builds when it is found; OFF when
# cross compiling (the package cannot be co-installed for a foreign architecture).
if(CMAKE_CROSSCOMPILING)
  set(_osteon_igtl_default OFF)
else()
  find_package(OpenIGTLink QUIET NO_MODULE)
  set(_osteon_igtl_default ${OpenIGTLink_FOUND})
endif()
option(OSTEON_WITH_OPENIGTLINK "Build the OpenIGTLink output (libopenigtlink-dev)" ${_osteon_igtl_default})
if(OSTEON_WITH_OPENIGTLINK)
  find_package(OpenIGTLink REQUIRED NO_MODULE)
  find_library(OSTEON_OPENIGTLINK_LIBRARY NAMES OpenIGTLink HINTS ${OpenIGTLink_LIBRARY_DIRS} REQUIRED)
  message(STATUS "OpenIGTLink output: yes (${OSTEON_OPENIGTLINK_LIBRARY}, protocol ${OpenIGTLink_PROTOCOL_VERSION})")
else()
  message(STATUS "OpenIGTLink output: no (OSTEON_WITH_OPENIGTLINK=OFF)")
endif()

# Eclipse Cyclone DDS (cyclonedds-dev, with idlc from cyclonedds-tools): the DDS output and
# `osteon watch` (README, "DDS"). ON when found, native and cross (the CMake package finds the
# host's /usr/bin/idlc itself when cross compiling).
find_package(CycloneDDS QUIET)
option(OSTEON_WITH_DDS "Build the DDS output and osteon watch (Cyclone DDS)" ${CycloneDDS_FOUND})
if(OSTEON_WITH_DDS)
  find_package(CycloneDDS REQUIRED)
  message(STATUS "DDS output: yes (Cyclone DDS ${CycloneDDS_VERSION})")
else()
  message(STATUS "DDS output: no (OSTEON_WITH_DDS=OFF)")
endif()

add_subdirectory(rt_core)
add_subdirectory(anatomy)
add_subdirectory(registration)  # load time: the template onto a patient's meshes (osteon register)
add_subdirectory(viz)
add_subdirectory(drivers)
add_subdirectory(firmware_bridge)
add_subdirectory(outputs)
add_subdirectory(bridge)
if(OSTEON_WITH_DDS)
  add_subdirectory(dds)
endif()
add_subdirectory(hil_mocks)
if(OSTEON_BUILD_APPS)
  add_subdirectory(web)  # the operator page (osteon run/demo --web): the daemon's, not a library of the API
  add_subdirectory(apps/osteon)
  # The peer of the hardware-in-the-loop VM (tests/hil): native builds (x86-64 guest) and the
  # aarch64 cross build (the arm64 guest, tests/hil/run-hil --arch arm64).
  if(NOT CMAKE_CROSSCOMPILING OR CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
    add_subdirectory(apps/mock_mannequin)
  endif()
endif()

if(OSTEON_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

# ---- Debian packages (cpack -G DEB) and the systemd unit; before tests/ (the package test
# needs the package's architecture) ----
include(OsteonPackaging)

if(OSTEON_BUILD_TESTS OR OSTEON_BUILD_BENCHMARKS)
  enable_testing()
  add_subdirectory(tests)
endif()

# ---- install + export: find_package(osteon CONFIG) gives the same osteon:: names ----
include(CMakePackageConfigHelpers)
install(EXPORT osteonTargets NAMESPACE osteon:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/osteon)
configure_package_config_file(cmake/osteonConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/osteonConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/osteon)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/osteonConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/osteonConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/osteonConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/osteon)
install(DIRECTORY examples/ DESTINATION ${CMAKE_INSTALL_DATADIR}/osteon/examples)
