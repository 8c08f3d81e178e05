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
# On x86-64 the fast path is compiled a second time for AVX2 + FMA (chosen at run time when the
# CPU has both; Debian's amd64 baseline is SSE2). aarch64 (NEON) and armhf have one build.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  # An object library of its own, whose object the check below finds by generator expression,
  # built at -O3 in every configuration, Debug included: the check needs everything inlined.
  add_library(osteon_step_avx2 OBJECT src/step_fast_avx2.cpp)
  target_compile_options(osteon_step_avx2 PRIVATE -O3 -fno-trapping-math -mavx2 -mfma)
  target_include_directories(osteon_step_avx2 PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(osteon_step_avx2 PRIVATE glm::glm)
  target_compile_definitions(osteon_step_avx2 PRIVATE GLM_FORCE_RADIANS GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL)
  target_compile_features(osteon_step_avx2 PRIVATE cxx_std_23)
  set_target_properties(osteon_step_avx2 PROPERTIES POSITION_INDEPENDENT_CODE ON)
  osteon_target_warnings(osteon_step_avx2)
  target_sources(osteon_rt_core PRIVATE $<TARGET_OBJECTS:osteon_step_avx2>)
  set_source_files_properties(src/step.cpp PROPERTIES COMPILE_DEFINITIONS OSTEON_STEP_AVX2=1)
  # An inline function with external linkage (a template of glm or the standard library) that
  # the AVX2 object defined would be a candidate for every caller in the program: the linker
  # keeps one copy, possibly the AVX2 one, and a CPU without AVX2 would then fault in baseline
  # code. A dynamic initializer in it would run AVX2 code at load time on every CPU. The check
  # fails the build when the object defines either.
  add_custom_command(TARGET osteon_rt_core POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} "-DOBJECT=$<TARGET_OBJECTS:osteon_step_avx2>"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_weak_symbols.cmake
    VERBATIM)
endif()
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
