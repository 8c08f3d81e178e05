# osteon::rt_core: the real-time half. Never allocates in its cycle-time entry points.
add_library(osteon_rt_core
  src/frame.cpp src/step.cpp src/step_fast.cpp                      # cycle time
  src/skeleton_model.cpp src/calibration.cpp src/rig_config.cpp)    # load time
add_library(osteon::rt_core ALIAS osteon_rt_core)
# The fast path's loops are written for the vectoriser, which GCC 12 runs in full at -O3 only
# (-O2 has the very-cheap cost model); every optimised configuration gets it for this file.
# -fno-trapping-math lets it turn the clamps into selects (osteon never traps on FP exceptions;
# no result changes).
set_source_files_properties(src/step_fast.cpp PROPERTIES COMPILE_OPTIONS
  "$<$<NOT:$<CONFIG:Debug>>:-O3>;-fno-trapping-math")
set_target_properties(osteon_rt_core PROPERTIES EXPORT_NAME rt_core OUTPUT_NAME osteon_rt_core
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_rt_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(osteon_rt_core PUBLIC glm::glm PRIVATE fmt::fmt PkgConfig::TOMLPP ZLIB::ZLIB)
# GLM's layout macros, once, for the library and all its consumers (see glm_config.hpp).
target_compile_definitions(osteon_rt_core PUBLIC GLM_FORCE_RADIANS GLM_FORCE_XYZW_ONLY
  GLM_ENABLE_EXPERIMENTAL)
target_compile_features(osteon_rt_core PUBLIC cxx_std_23)
osteon_target_warnings(osteon_rt_core)
install(TARGETS osteon_rt_core EXPORT osteonTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
