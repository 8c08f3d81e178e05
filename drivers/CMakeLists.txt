# osteon::drivers: the transport interfaces (header-only for now); the real drivers join here.
add_library(osteon_drivers INTERFACE)
add_library(osteon::drivers ALIAS osteon_drivers)
set_target_properties(osteon_drivers PROPERTIES EXPORT_NAME drivers)
target_include_directories(osteon_drivers INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(osteon_drivers INTERFACE cxx_std_23)
install(TARGETS osteon_drivers EXPORT osteonTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
