# Debian packages with CPack: `cpack -G DEB` in a build directory gives osteon_<version>_<arch>.deb
# for that build's target (native amd64, or arm64 / armhf from the cross presets). README,
# "Deploying to a board".
#
# Contents: /usr/bin/osteon, the static libraries, headers and CMake package config (what
# `cmake --install` installs), the examples (/usr/share/osteon/examples) and the systemd unit
# (/lib/systemd/system/osteon.service, component osteon_systemd, packaged only: see below).

# ---- Debian architecture of the build's target, never of the build machine ----
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  set(_osteon_deb_arch arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^arm")
  if(CMAKE_LIBRARY_ARCHITECTURE MATCHES "gnueabihf$")
    set(_osteon_deb_arch armhf)
  else()
    set(_osteon_deb_arch armel)
  endif()
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(_osteon_deb_arch amd64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^i.86$")
  set(_osteon_deb_arch i386)
elseif(NOT CMAKE_CROSSCOMPILING)
  execute_process(COMMAND dpkg --print-architecture OUTPUT_VARIABLE _osteon_deb_arch
    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
endif()
if(NOT _osteon_deb_arch)
  message(WARNING "OsteonPackaging: no Debian architecture known for ${CMAKE_SYSTEM_PROCESSOR}; "
    "set OSTEON_DEB_ARCHITECTURE")
  set(_osteon_deb_arch unknown)
endif()
set(OSTEON_DEB_ARCHITECTURE ${_osteon_deb_arch} CACHE STRING
  "Debian architecture of the package (default: from CMAKE_SYSTEM_PROCESSOR / CMAKE_LIBRARY_ARCHITECTURE)")

# ---- the systemd unit ----
# An absolute destination, in its own component excluded from the default install: CPack installs
# it into the package root (./lib/systemd/system, where Debian 12 packages put units), while a
# plain `cmake --install --prefix DIR` (the consumer test) never writes to the host's /lib.
install(FILES ${PROJECT_SOURCE_DIR}/packaging/osteon.service
  DESTINATION /lib/systemd/system COMPONENT osteon_systemd EXCLUDE_FROM_ALL)

# ---- package metadata ----
set(OSTEON_PACKAGE_MAINTAINER "Osteon maintainers <maintainers@users.noreply.osteon.example>"
  CACHE STRING "Maintainer field of the Debian package")
set(CPACK_PACKAGE_NAME osteon)
set(CPACK_PACKAGE_VENDOR osteon)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_DESCRIPTION
  "The osteon daemon (osteon run CONFIG) reads a physical mannequin's joint encoders over \
SocketCAN, USB HID or GPIO quadrature and drives a virtual patient skeleton from them at 1 kHz on a \
real-time loop. Ships the daemon with its systemd unit, example mannequin configs, and the osteon \
C++ libraries (static), headers and CMake package config for find_package(osteon CONFIG).")
set(CPACK_PACKAGE_CONTACT "${OSTEON_PACKAGE_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${OSTEON_PACKAGE_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${OSTEON_DEB_ARCHITECTURE})
set(CPACK_DEBIAN_FILE_NAME "osteon_${PROJECT_VERSION}_${OSTEON_DEB_ARCHITECTURE}.deb")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)   # the cross toolchain's strip (CMAKE_STRIP) for cross builds
# ... and the static libraries lose their debug info (RelWithDebInfo: 40 MB -> a few).
set(CPACK_OSTEON_STRIP "${CMAKE_STRIP}")
set(CPACK_PRE_BUILD_SCRIPTS ${CMAKE_CURRENT_LIST_DIR}/OsteonStripArchives.cmake)

# Dependencies, explicit: dpkg-shlibdeps needs the target's dpkg database, which a cross build
# machine need not have. These are the NEEDED entries of /usr/bin/osteon (readelf -d, the same on
# amd64, arm64 and armhf) mapped to their Debian 12 packages, with the minimum versions of those
# packages' shlibs files. Keep in step with the executable's link line.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS OFF)
set(CPACK_DEBIAN_PACKAGE_DEPENDS
  "libassimp5 (>= 5.2.5~ds0), libtinyobjloader2rc10 (>= 2.0.0~rc10+dfsg), libfmt9 (>= 9.1.0+ds1), \
libtomlplusplus3 (>= 3.3.0+ds), libhidapi-hidraw0 (>= 0.13.1), libgpiod2 (>= 1.6.3), libdraco7 (>= 1.5.5), \
zlib1g (>= 1:1.2.3.3.dfsg-1), libstdc++6 (>= 12), libgcc-s1 (>= 3.0), libc6 (>= 2.36)")
if(OSTEON_WITH_OPENIGTLINK)  # native builds only (libopenigtlink-dev has no foreign-arch copy)
  string(APPEND CPACK_DEBIAN_PACKAGE_DEPENDS ", libopenigtlink1.11 (>= 1.11.0)")
endif()
if(OSTEON_WITH_DDS)  # the DDS output: libddsc.so.0debian
  string(APPEND CPACK_DEBIAN_PACKAGE_DEPENDS ", libddsc0debian (>= 0.10.2)")
endif()
# The operator page (osteon run|demo --web) loads three.js from Debian's libjs-three.
string(APPEND CPACK_DEBIAN_PACKAGE_DEPENDS ", libjs-three")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "can-utils")

# Everything `cmake --install` installs, plus the unit's component.
set(CPACK_INSTALL_CMAKE_PROJECTS
  "${PROJECT_BINARY_DIR};${PROJECT_NAME};ALL;/"
  "${PROJECT_BINARY_DIR};${PROJECT_NAME};osteon_systemd;/")
set(CPACK_GENERATOR DEB)
set(CPACK_SOURCE_GENERATOR "")
include(CPack)
