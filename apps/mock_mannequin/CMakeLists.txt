# osteon-mock-mannequin: the mock mannequin on real kernel interfaces (vcan, uhid, gpio-sim) and
# the checker of osteon's output, for the hardware-in-the-loop VM (tests/hil).
add_executable(osteon-mock-mannequin main.cpp)
target_link_libraries(osteon-mock-mannequin PRIVATE osteon::bridge osteon::hil_mocks osteon::drivers osteon::rt_core
  nlohmann_json::nlohmann_json fmt::fmt PkgConfig::TOMLPP)
osteon_target_warnings(osteon-mock-mannequin)
target_link_options(osteon-mock-mannequin PRIVATE -Wl,--as-needed)
