# osteon::hil_mocks: in-process stand-ins for the mannequin's devices (hardware-in-the-loop
# tests without hardware): mock transports (CAN bus, HID device, GPIO lines) with fault
# injection, implementing the osteon::drivers interfaces, a CiA 406 encoder node, the mock
# mannequin, the kernel endpoints of the HIL VM, and the mock mannequin behind osteon::bridge's
# transport factory seam (MockMannequinTransports, and the built-in demo config), and a whole
# mannequin simulated behind every transport of a config (SimulatedMannequin, the tests'). Nothing
# of production links it; it links the bridge (it implements the bridge's seam).
file(READ ${PROJECT_SOURCE_DIR}/examples/demo-mannequin.toml OSTEON_DEMO_CONFIG)
configure_file(src/demo_config.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/demo_config.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/demo-mannequin.toml)
add_library(osteon_hil_mocks src/mock_transports.cpp src/cia406_node.cpp src/mock_mannequin.cpp
  src/kernel_endpoints.cpp src/mock_mannequin_transports.cpp src/simulated_mannequin.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/demo_config.cpp)
add_library(osteon::hil_mocks ALIAS osteon_hil_mocks)
set_target_properties(osteon_hil_mocks PROPERTIES EXPORT_NAME hil_mocks OUTPUT_NAME osteon_hil_mocks
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_hil_mocks PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(osteon_hil_mocks PUBLIC osteon::bridge osteon::firmware_bridge osteon::drivers osteon::rt_core
  PRIVATE fmt::fmt PkgConfig::TOMLPP)
target_compile_features(osteon_hil_mocks PUBLIC cxx_std_23)
osteon_target_warnings(osteon_hil_mocks)
install(TARGETS osteon_hil_mocks EXPORT osteonTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
