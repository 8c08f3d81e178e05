# osteon::firmware_bridge: device bytes -> Readings. Load time: DBC and HID report map parsing
# (may allocate, returns Result). Cycle time: every decode() is noexcept and never allocates.
add_library(osteon_firmware_bridge
  src/dbc.cpp src/hid_map.cpp src/reference_protocol.cpp              # load time (+ encoders)
  src/can_decoder.cpp src/quadrature.cpp src/cia406.cpp)              # cycle time (and their builders)
add_library(osteon::firmware_bridge ALIAS osteon_firmware_bridge)
set_target_properties(osteon_firmware_bridge PROPERTIES EXPORT_NAME firmware_bridge
  OUTPUT_NAME osteon_firmware_bridge POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_firmware_bridge PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(osteon_firmware_bridge PUBLIC osteon::rt_core osteon::drivers
  PRIVATE fmt::fmt PkgConfig::TOMLPP)
target_compile_features(osteon_firmware_bridge PUBLIC cxx_std_23)
osteon_target_warnings(osteon_firmware_bridge)
install(TARGETS osteon_firmware_bridge EXPORT osteonTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/osteon/firmware_bridge)
