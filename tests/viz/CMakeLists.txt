osteon_add_test(osteon_viz_tests SOURCES gltf_export_test.cpp figure_test.cpp
  LIBS osteon::viz osteon::tinygltf osteon::anatomy osteon::rt_core nlohmann_json::nlohmann_json fmt::fmt LABELS unit)

# The Khronos glTF-Validator (node + npm) on the exported files: host only (label host).
if(OSTEON_BUILD_APPS AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME osteon_gltf_validator
    COMMAND ${CMAKE_COMMAND}
      -DOSTEON=$<TARGET_FILE:osteon>
      -DPOSES=${CMAKE_CURRENT_SOURCE_DIR}/data/builtin-poses.jsonl
      -DSCRIPT=${CMAKE_CURRENT_SOURCE_DIR}/validate.mjs
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/validator
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_validator.cmake)
  set_tests_properties(osteon_gltf_validator PROPERTIES LABELS "host" TIMEOUT 400)
endif()
