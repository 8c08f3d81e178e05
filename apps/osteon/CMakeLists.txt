# The osteon executable: argument parsing, printing and signal wiring around osteon::bridge.
# `osteon demo` (and a kind = "mock" transport in `osteon run`) takes the mock mannequin from
# osteon::hil_mocks through the bridge's transport factory seam.
add_executable(osteon main.cpp register_cmd.cpp)
target_link_libraries(osteon PRIVATE osteon::bridge osteon::web osteon::hil_mocks osteon::viz osteon::outputs osteon::registration osteon::anatomy
  osteon::rt_core CLI11::CLI11 fmt::fmt)
osteon_target_warnings(osteon)
# Only the libraries osteon calls end up NEEDED (assimp's config drags in draco and minizip),
# which keeps the Debian package's Depends exact.
target_link_options(osteon PRIVATE -Wl,--as-needed)
install(TARGETS osteon EXPORT osteonTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The DDS output and `osteon watch` (OSTEON_WITH_DDS); --version says whether they are in.
if(OSTEON_WITH_DDS)
  target_link_libraries(osteon PRIVATE osteon::dds)
  target_compile_definitions(osteon PRIVATE OSTEON_HAVE_DDS=1 OSTEON_CYCLONEDDS_VERSION="${CycloneDDS_VERSION}")
else()
  target_compile_definitions(osteon PRIVATE OSTEON_HAVE_DDS=0)
endif()
