osteon_add_test(osteon_cli_tests SOURCES cli_test.cpp LIBS nlohmann_json::nlohmann_json osteon::anatomy LABELS unit)
target_compile_definitions(osteon_cli_tests PRIVATE OSTEON_EXE="$<TARGET_FILE:osteon>"
  OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(osteon_cli_tests osteon)
# Cross builds: the tests spawn osteon through the same emulator ctest uses (empty natively).
set(_osteon_emulator "")
if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " _osteon_emulator)
endif()
target_compile_definitions(osteon_cli_tests PRIVATE OSTEON_EMULATOR="${_osteon_emulator}")
