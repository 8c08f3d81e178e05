# Cross build for 64-bit ARM Linux (aarch64) with Debian 12's cross compiler
# (g++-12-aarch64-linux-gnu) and the target's libraries from Debian multiarch (dpkg architecture
# arm64): bash .ci/install-deps --cross. Self-contained: pass only
#   cmake -S . -B build/x -DCMAKE_TOOLCHAIN_FILE=toolchains/aarch64-linux-gnu.cmake
# (or cmake --preset cross-aarch64).
# Target binaries run through qemu-user (the build machines have no binfmt_misc), so ctest and
# gtest_discover_tests work as natively.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)   # Debian's DEB_HOST_GNU_CPU for arm64
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc-12)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++-12)

# No sysroot: Debian's cross gcc already searches /usr/include and /usr/lib/aarch64-linux-gnu,
# where multiarch puts the target's libraries. CMake must search the host's prefixes too (BOTH):
# with ONLY, glm's architecture-independent package config in /usr/share/cmake is not found.
# Which architecture's package configs find_package(... CONFIG) picks is decided by
# CMAKE_LIBRARY_ARCHITECTURE above: <prefix>/lib/aarch64-linux-gnu/cmake/<name> is searched, never
# /usr/lib/x86_64-linux-gnu/cmake (checked: every *_DIR in the cache and every library on the link
# lines is under /usr/lib/aarch64-linux-gnu or, for the header-only glm, nlohmann_json and CLI11,
# /usr/share/cmake). Debian's configs are built on the target architecture, so none has host paths
# baked in. One trap: assimp's config links /usr/lib/aarch64-linux-gnu/libz.so and .../librt.a by
# absolute path, but libassimp-dev depends on neither zlib1g-dev nor libc6-dev; install-deps
# --cross installs both for each target (else: "libz.so ... missing and no known rule to make it").
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)

# pkg-config sees only the target's .pc files (else it would hand out x86-64 libraries).
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "")

# Run target binaries (tests, gtest_discover_tests, the CLI tests' osteon) under qemu-user. With
# libc6:arm64 installed, plain qemu-aarch64 finds the multiarch loader and libc; no -L needed.
if(EXISTS /usr/bin/qemu-aarch64)
  set(CMAKE_CROSSCOMPILING_EMULATOR /usr/bin/qemu-aarch64)
else()
  set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64)
endif()
