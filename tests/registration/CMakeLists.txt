# Synthetic patients with known truth (test support for registration): a labelled template's
# parts subdivided, jittered, warped, posed in a scanner frame (mm), noised, with scan defects.
add_library(osteon_synthetic_patient STATIC synthetic_patient.cpp)
target_include_directories(osteon_synthetic_patient PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(osteon_synthetic_patient PUBLIC osteon::anatomy osteon::rt_core glm::glm)
osteon_target_warnings(osteon_synthetic_patient)

osteon_add_test(osteon_synthetic_patient_tests SOURCES synthetic_patient_test.cpp
  LIBS osteon_synthetic_patient osteon::anatomy osteon::rt_core LABELS unit)
target_compile_definitions(osteon_synthetic_patient_tests PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Registration on patients with known truth. The sanitizer and cross builds (qemu-user) register
# small meshes (OSTEON_REGISTRATION_SMALL); the native builds real-sized ones (20k-80k vertices).
osteon_add_test(osteon_registration_tests SOURCES registration_test.cpp
  LIBS osteon::registration osteon_synthetic_patient osteon::anatomy osteon::rt_core fmt::fmt LABELS unit)
target_compile_definitions(osteon_registration_tests PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(CMAKE_CROSSCOMPILING OR OSTEON_SANITIZE)
  target_compile_definitions(osteon_registration_tests PRIVATE OSTEON_REGISTRATION_SMALL=1)
endif()
