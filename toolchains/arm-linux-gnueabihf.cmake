# Cross build for 32-bit ARM Linux, hard-float (armhf, ARMv7) with Debian 12's cross compiler
# (g++-12-arm-linux-gnueabihf) and the target's libraries from Debian multiarch (dpkg architecture
# armhf): bash .ci/install-deps --cross. Self-contained: pass only
#   cmake -S . -B build/x -DCMAKE_TOOLCHAIN_FILE=toolchains/arm-linux-gnueabihf.cmake
# (or cmake --preset cross-armhf).
# Target binaries run through qemu-user (the build machines have no binfmt_misc), so ctest and
# gtest_discover_tests work as natively.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR arm)   # Debian's DEB_HOST_GNU_CPU for armhf
set(CMAKE_LIBRARY_ARCHITECTURE arm-linux-gnueabihf)

set(CMAKE_C_COMPILER arm-linux-gnueabihf-gcc-12)
set(CMAKE_CXX_COMPILER arm-linux-gnueabihf-g++-12)
# GCC's -Wpsabi notes ("parameter passing for argument of type ... changed in GCC 7.1") concern
# mixing with code built by GCC < 7.1; every binary here and in Debian 12 is built by GCC 12.
set(CMAKE_CXX_FLAGS_INIT "-Wno-psabi")

# No sysroot: Debian's cross gcc already searches /usr/include and /usr/lib/arm-linux-gnueabihf,
# where multiarch puts the target's libraries. CMake must search the host's prefixes too (BOTH):
# with ONLY, glm's architecture-independent package config in /usr/share/cmake is not found.
# Which architecture's package configs find_package(... CONFIG) picks is decided by
# CMAKE_LIBRARY_ARCHITECTURE above: <prefix>/lib/arm-linux-gnueabihf/cmake/<name> is searched, never
# /usr/lib/x86_64-linux-gnu/cmake (checked: every *_DIR in the cache and every library on the link
# lines is under /usr/lib/arm-linux-gnueabihf or, for the header-only glm, nlohmann_json and CLI11,
# /usr/share/cmake). Debian's configs are built on the target architecture, so none has host paths
# baked in. One trap: assimp's config links /usr/lib/arm-linux-gnueabihf/libz.so and .../librt.a by
# absolute path, but libassimp-dev depends on neither zlib1g-dev nor libc6-dev; install-deps
# --cross installs both for each target (else: "libz.so ... missing and no known rule to make it").
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)

# pkg-config sees only the target's .pc files (else it would hand out x86-64 libraries).
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/arm-linux-gnueabihf/pkgconfig:/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "")

# Run target binaries (tests, gtest_discover_tests, the CLI tests' osteon) under qemu-user. With
# libc6:armhf installed, plain qemu-arm finds the multiarch loader and libc; no -L needed.
if(EXISTS /usr/bin/qemu-arm)
  set(CMAKE_CROSSCOMPILING_EMULATOR /usr/bin/qemu-arm)
else()
  set(CMAKE_CROSSCOMPILING_EMULATOR qemu-arm)
endif()
