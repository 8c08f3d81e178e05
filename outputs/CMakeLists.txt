# osteon::outputs: where the real-time loop hands each cycle's pose (OpenIGTLink, UDP, shared
# memory, pose lines); osteon::client: the C library that reads the shared-memory pose.

# ---- osteon::client: C99, shared (a game-engine plugin loads it) ----
add_library(osteon_client SHARED client/osteon_client.c)
add_library(osteon::client ALIAS osteon_client)
set_target_properties(osteon_client PROPERTIES EXPORT_NAME client OUTPUT_NAME osteon_client
  C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF C_VISIBILITY_PRESET hidden
  VERSION 1.0.0 SOVERSION 1)  # SOVERSION follows OSTEON_CLIENT_ABI_VERSION
target_include_directories(osteon_client PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/client/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
osteon_target_c_warnings(osteon_client)
install(TARGETS osteon_client EXPORT osteonTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES client/include/osteon_client.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# ---- osteon::outputs ----
if(OSTEON_WITH_OPENIGTLINK)
  set(OSTEON_HAVE_OPENIGTLINK_01 1)
  set(OSTEON_OUTPUTS_BUILD_SUMMARY
    "OpenIGTLink output: yes (libOpenIGTLink ${OpenIGTLink_VERSION_MAJOR}.${OpenIGTLink_VERSION_MINOR}.${OpenIGTLink_VERSION_PATCH}, protocol ${OpenIGTLink_PROTOCOL_VERSION})")
else()
  set(OSTEON_HAVE_OPENIGTLINK_01 0)
  set(OSTEON_OUTPUTS_BUILD_SUMMARY "OpenIGTLink output: no (built with OSTEON_WITH_OPENIGTLINK=OFF)")
endif()
configure_file(include/osteon/outputs/build_info.hpp.in
  ${CMAKE_CURRENT_BINARY_DIR}/include/osteon/outputs/build_info.hpp @ONLY)

add_library(osteon_outputs
  src/output.cpp src/udp.cpp src/shm.cpp src/pose_lines.cpp src/openigtlink.cpp)
add_library(osteon::outputs ALIAS osteon_outputs)
set_target_properties(osteon_outputs PROPERTIES EXPORT_NAME outputs OUTPUT_NAME osteon_outputs
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_outputs
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE
    # header-only: osteon_client.h (the segment layout)
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/client/include>)
target_link_libraries(osteon_outputs PUBLIC osteon::rt_core PRIVATE fmt::fmt)
if(OSTEON_WITH_OPENIGTLINK)
  # Debian's OpenIGTLinkConfig.cmake defines no target: include dirs and the library by path
  # (SYSTEM: its headers are not warning-clean under the project's flags).
  target_include_directories(osteon_outputs SYSTEM PRIVATE ${OpenIGTLink_INCLUDE_DIRS})
  target_link_libraries(osteon_outputs PRIVATE ${OSTEON_OPENIGTLINK_LIBRARY})
endif()
target_compile_features(osteon_outputs PUBLIC cxx_std_23)
osteon_target_warnings(osteon_outputs)
install(TARGETS osteon_outputs EXPORT osteonTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN "*.in" EXCLUDE)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/osteon/outputs/build_info.hpp
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/osteon/outputs)
