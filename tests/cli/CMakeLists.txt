osteon_add_test(osteon_cli_tests SOURCES cli_test.cpp LIBS nlohmann_json::nlohmann_json osteon::anatomy LABELS unit)
target_compile_definitions(osteon_cli_tests PRIVATE OSTEON_EXE="$<TARGET_FILE:osteon>"
  OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(osteon_cli_tests osteon)
