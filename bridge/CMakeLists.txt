# osteon::bridge: the path a mannequin's frames take to the simulator, as a library: the
# mannequin config (schema, parsing, validation), the sources (transport + decoders ->
# readings), the transport factory seam, the cycle, the loop (scheduling, priorities, overrun
# policy, statistics), the cycle snapshot, the real-time log, record and replay, the bench's
# measuring loop and the embedding API (pipeline.hpp). The daemon (apps/osteon), the tests and a
# simulator's own process all link this one. It knows no mock: mocks plug in through the
# TransportFactory seam, from outside.
file(READ ${PROJECT_SOURCE_DIR}/firmware_bridge/data/osteon-mannequin.dbc OSTEON_REF_DBC)
file(READ ${PROJECT_SOURCE_DIR}/firmware_bridge/data/osteon-mannequin-hid.toml OSTEON_REF_HID)
configure_file(src/reference_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/reference_data.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/firmware_bridge/data/osteon-mannequin.dbc
  ${PROJECT_SOURCE_DIR}/firmware_bridge/data/osteon-mannequin-hid.toml)

add_library(osteon_bridge src/bridge.cpp src/recording.cpp src/bench.cpp src/pipeline.cpp src/service_notify.cpp src/seccomp.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/reference_data.cpp)
add_library(osteon::bridge ALIAS osteon_bridge)
set_target_properties(osteon_bridge PROPERTIES EXPORT_NAME bridge OUTPUT_NAME osteon_bridge
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_bridge PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# fmt is public: rt_log.hpp formats on the real-time thread with fmt::format_to_n.
target_link_libraries(osteon_bridge
  PUBLIC osteon::anatomy osteon::rt_core osteon::firmware_bridge osteon::drivers osteon::outputs fmt::fmt
  PRIVATE PkgConfig::TOMLPP nlohmann_json::nlohmann_json)
target_compile_features(osteon_bridge PUBLIC cxx_std_23)
osteon_target_warnings(osteon_bridge)
install(TARGETS osteon_bridge EXPORT osteonTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# A relative `rig = "PATH"` is looked for in the config's folder, then in the installed examples,
# then in the source tree's examples/ (a build).
target_compile_definitions(osteon_bridge PRIVATE
  OSTEON_INSTALLED_EXAMPLES="${CMAKE_INSTALL_FULL_DATADIR}/osteon/examples"
  OSTEON_SOURCE_EXAMPLES="${PROJECT_SOURCE_DIR}/examples")
