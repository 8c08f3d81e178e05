osteon_add_test(osteon_viz_tests SOURCES gltf_export_test.cpp figure_test.cpp
  LIBS osteon::viz osteon::tinygltf osteon::anatomy osteon::rt_core nlohmann_json::nlohmann_json fmt::fmt LABELS unit)
