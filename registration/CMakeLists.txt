# osteon::registration: a patient's bone meshes labelled from the generic model (the template,
# data/template/). Load time only, above osteon::anatomy; the real-time libraries never link it.
# Eigen 3 (libeigen3-dev): the similarity (Umeyama) and the sparse solve of the non-rigid stage;
# nanoflann (libnanoflann-dev, 1.4.3: the pre-1.5 API): nearest neighbours. Both header-only and
# private: nothing of them is in the installed headers, so consumers need neither.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)

add_library(osteon_registration
  src/template.cpp src/surface.cpp src/similarity.cpp src/nonrigid.cpp src/transfer.cpp
  src/local_fit.cpp src/register.cpp src/report.cpp)
add_library(osteon::registration ALIAS osteon_registration)
set_target_properties(osteon_registration PROPERTIES EXPORT_NAME registration
  OUTPUT_NAME osteon_registration POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_registration PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(osteon_registration SYSTEM PRIVATE ${NANOFLANN_INCLUDE_DIR})
target_link_libraries(osteon_registration PUBLIC osteon::anatomy
  PRIVATE $<BUILD_INTERFACE:Eigen3::Eigen> nlohmann_json::nlohmann_json fmt::fmt)
# Where the generic template is: installed under share/osteon/template; the source tree's copy
# for builds that run from the build folder (OSTEON_TEMPLATE_DIR in the environment overrides).
target_compile_definitions(osteon_registration PRIVATE
  OSTEON_TEMPLATE_INSTALL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/osteon/template"
  OSTEON_TEMPLATE_SOURCE_DIR="${PROJECT_SOURCE_DIR}/data/template")
# Optimised in every configuration (Debug and the sanitizer builds too): Eigen at -O0 is tens of
# times slower, and the tests register real-sized meshes. One precompiled header carries Eigen
# and nanoflann for all the sources.
target_compile_options(osteon_registration PRIVATE -O2)
target_precompile_headers(osteon_registration PRIVATE src/pch.hpp)
osteon_target_warnings(osteon_registration)
install(TARGETS osteon_registration EXPORT osteonTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/template/ DESTINATION ${CMAKE_INSTALL_DATADIR}/osteon/template
  FILES_MATCHING PATTERN "*.obj" PATTERN "*.json" PATTERN "*.md")
