# The bridge (config -> loop) as a library the tests can drive, and the osteon executable.
file(READ ${PROJECT_SOURCE_DIR}/firmware_bridge/data/osteon-mannequin.dbc OSTEON_REF_DBC)
file(READ ${PROJECT_SOURCE_DIR}/firmware_bridge/data/osteon-mannequin-hid.toml OSTEON_REF_HID)
file(READ ${PROJECT_SOURCE_DIR}/examples/demo-mannequin.toml OSTEON_DEMO_CONFIG)
configure_file(reference_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/reference_data.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/firmware_bridge/data/osteon-mannequin.dbc
  ${PROJECT_SOURCE_DIR}/firmware_bridge/data/osteon-mannequin-hid.toml
  ${PROJECT_SOURCE_DIR}/examples/demo-mannequin.toml)

add_library(osteon_bridge STATIC bridge.cpp recording.cpp bench.cpp ${CMAKE_CURRENT_BINARY_DIR}/reference_data.cpp)
target_include_directories(osteon_bridge PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(osteon_bridge PUBLIC osteon::anatomy osteon::rt_core osteon::firmware_bridge osteon::drivers osteon::outputs
  osteon::hil_mocks PRIVATE fmt::fmt PkgConfig::TOMLPP)
osteon_target_warnings(osteon_bridge)

add_executable(osteon main.cpp)
target_link_libraries(osteon PRIVATE osteon_bridge osteon::viz osteon::outputs osteon::anatomy osteon::rt_core CLI11::CLI11 fmt::fmt)
osteon_target_warnings(osteon)
# Only the libraries osteon calls end up NEEDED (assimp's config drags in draco and minizip),
# which keeps the Debian package's Depends exact.
target_link_options(osteon PRIVATE -Wl,--as-needed)
install(TARGETS osteon EXPORT osteonTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
