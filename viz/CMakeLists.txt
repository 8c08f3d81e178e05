# osteon::viz: seeing the frames: the skinned skeleton as glTF 2.0 binary (.glb, with an
# animation from recorded poses) and an SVG figure of the frames. Load-time tools only.

# tinygltf (Debian's libtinygltf-dev) is compiled here from its header, with image support off:
# only the header is needed, so every target architecture builds it (Debian's libtinygltf.so is
# architecture-specific and would need a multiarch copy per cross target).
add_library(osteon_tinygltf STATIC src/tiny_gltf.cpp)
add_library(osteon::tinygltf ALIAS osteon_tinygltf)
set_target_properties(osteon_tinygltf PROPERTIES EXPORT_NAME tinygltf POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_tinygltf SYSTEM PUBLIC $<BUILD_INTERFACE:${TINYGLTF_INCLUDE_DIR}>)
target_compile_definitions(osteon_tinygltf PUBLIC
  TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
target_link_libraries(osteon_tinygltf PUBLIC nlohmann_json::nlohmann_json)

add_library(osteon_viz src/gltf_export.cpp src/poses.cpp src/skin.cpp src/figure.cpp)
add_library(osteon::viz ALIAS osteon_viz)
set_target_properties(osteon_viz PROPERTIES EXPORT_NAME viz OUTPUT_NAME osteon_viz
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_viz PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(osteon_viz PUBLIC osteon::anatomy osteon::rt_core
  PRIVATE osteon::tinygltf nlohmann_json::nlohmann_json fmt::fmt)
osteon_target_warnings(osteon_viz)
install(TARGETS osteon_viz osteon_tinygltf EXPORT osteonTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
