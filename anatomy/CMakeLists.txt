# osteon::anatomy: the load-time half (meshes, manifests, recipes, bone frames, the generic
# model). May allocate and fail with a clear error; never used inside the real-time cycle.

file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/seed_recipe.json OSTEON_SEED_RECIPE)
configure_file(src/builtin_recipe.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_recipe.cpp @ONLY)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/builtin_rig.toml OSTEON_BUILTIN_RIG)
configure_file(src/builtin_rig.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_rig.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS data/seed_recipe.json data/builtin_rig.toml)

add_library(osteon_anatomy
  src/mesh.cpp src/manifest.cpp src/recipe.cpp src/geometry.cpp src/robust.cpp src/frames.cpp
  src/generator.cpp ${CMAKE_CURRENT_BINARY_DIR}/builtin_recipe.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/builtin_rig.cpp)
add_library(osteon::anatomy ALIAS osteon_anatomy)
set_target_properties(osteon_anatomy PROPERTIES EXPORT_NAME anatomy OUTPUT_NAME osteon_anatomy
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_anatomy PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(osteon_anatomy PUBLIC osteon::rt_core
  PRIVATE nlohmann_json::nlohmann_json fmt::fmt tinyobjloader::tinyobjloader_double assimp::assimp)
osteon_target_warnings(osteon_anatomy)
install(TARGETS osteon_anatomy EXPORT osteonTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES data/seed_recipe.json data/builtin_rig.toml DESTINATION ${CMAKE_INSTALL_DATADIR}/osteon)
