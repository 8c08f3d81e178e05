# osteon::drivers: the transport interfaces and the real drivers (SocketCAN, hidapi hidraw,
# libgpiod 1.6). Both C libraries come through pkg-config, like toml++ (cross-build friendly).
pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)
pkg_check_modules(LIBGPIOD REQUIRED IMPORTED_TARGET libgpiod)

add_library(osteon_drivers src/socketcan.cpp src/hid.cpp src/gpio.cpp src/clock.cpp)
add_library(osteon::drivers ALIAS osteon_drivers)
set_target_properties(osteon_drivers PROPERTIES EXPORT_NAME drivers OUTPUT_NAME osteon_drivers
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_drivers PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# rt_core for Result<T>/Error only.
target_link_libraries(osteon_drivers PUBLIC osteon::rt_core
  PRIVATE fmt::fmt PkgConfig::HIDAPI PkgConfig::LIBGPIOD)
target_compile_features(osteon_drivers PUBLIC cxx_std_23)
osteon_target_warnings(osteon_drivers)
install(TARGETS osteon_drivers EXPORT osteonTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
