add_executable(osteon main.cpp)
target_link_libraries(osteon PRIVATE osteon::anatomy osteon::rt_core osteon::outputs CLI11::CLI11 fmt::fmt)
osteon_target_warnings(osteon)
install(TARGETS osteon EXPORT osteonTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
