osteon_add_test(osteon_cli_tests SOURCES cli_test.cpp register_cli_test.cpp
  LIBS nlohmann_json::nlohmann_json osteon::anatomy osteon_synthetic_patient LABELS unit)
target_compile_definitions(osteon_cli_tests PRIVATE OSTEON_EXE="$<TARGET_FILE:osteon>"
  OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(osteon_cli_tests osteon)
# Cross builds: the tests spawn osteon through the same emulator ctest uses (empty natively).
set(_osteon_emulator "")
if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " _osteon_emulator)
endif()
target_compile_definitions(osteon_cli_tests PRIVATE OSTEON_EMULATOR="${_osteon_emulator}")
# The sanitizer and cross builds run the registration cases that cover the command's paths only
# (each registration is 10-30 s there); see tests/registration/CMakeLists.txt.
if(CMAKE_CROSSCOMPILING OR OSTEON_SANITIZE)
  target_compile_definitions(osteon_cli_tests PRIVATE OSTEON_REGISTRATION_SMALL=1)
endif()

# A whole synthetic patient: osteon register -> osteon export -> the Khronos glTF-Validator
# (label host, like osteon_gltf_validator: node and npm).
# Native, unsanitized builds only: 21 registrations are minutes under a sanitizer.
if(NOT CMAKE_CROSSCOMPILING AND NOT OSTEON_SANITIZE)
  add_executable(osteon_test_make_patient make_patient.cpp)
  target_link_libraries(osteon_test_make_patient PRIVATE osteon_synthetic_patient osteon::anatomy)
  osteon_target_warnings(osteon_test_make_patient)
  add_test(NAME osteon_register_gltf_validator
    COMMAND ${CMAKE_COMMAND}
      -DOSTEON=$<TARGET_FILE:osteon>
      -DMAKE_PATIENT=$<TARGET_FILE:osteon_test_make_patient>
      -DTEMPLATE=${PROJECT_SOURCE_DIR}/data/template/template.json
      -DVIZ_DIR=${PROJECT_SOURCE_DIR}/tests/viz
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/register_validator
      -DMIN_VERTICES=1500
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_register_validator.cmake)
  set_tests_properties(osteon_register_gltf_validator PROPERTIES LABELS "host" TIMEOUT 600)
endif()
