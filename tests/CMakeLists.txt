find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# Where the real OpenSim meshes are (tests skip with a message when absent).
set(OSTEON_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Folder holding opensim/ test meshes")

function(osteon_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE OSTEON_SHARED_DATA="${OSTEON_SHARED_DATA}")
  osteon_target_warnings(${name})
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" DISCOVERY_TIMEOUT 60)
endfunction()

if(OSTEON_BUILD_TESTS)
  osteon_add_test(osteon_rt_core_tests
    SOURCES rt_core/frame_test.cpp rt_core/step_test.cpp rt_core/calibration_test.cpp
            rt_core/skeleton_model_test.cpp rt_core/step_accuracy_test.cpp
    LIBS osteon::rt_core osteon::anatomy LABELS unit)
  target_compile_definitions(osteon_rt_core_tests PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # Its own executable: it replaces the global operator new / delete.
  osteon_add_test(osteon_rt_alloc_tests SOURCES rt_core/alloc_test.cpp support/alloc_guard.cpp
    LIBS osteon::rt_core osteon::anatomy LABELS unit)
  # GCC sees malloc/free behind the replaced operators once inlined; that pairing is the point.
  target_compile_options(osteon_rt_alloc_tests PRIVATE -Wno-mismatched-new-delete)
  osteon_add_test(osteon_anatomy_tests
    SOURCES anatomy/mesh_test.cpp anatomy/manifest_test.cpp anatomy/recipe_test.cpp
            anatomy/geometry_test.cpp anatomy/frames_test.cpp anatomy/generator_test.cpp
            anatomy/robust_test.cpp anatomy/opensim_test.cpp anatomy/fuzz_regression_test.cpp
    LIBS osteon::anatomy osteon::rt_core fmt::fmt LABELS unit)
  target_compile_definitions(osteon_anatomy_tests PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  osteon_add_test(osteon_drivers_tests
    SOURCES drivers/socketcan_test.cpp drivers/hid_test.cpp drivers/gpio_test.cpp
            drivers/mock_transports_test.cpp drivers/gpio_link_test.cpp
    LIBS osteon::drivers osteon::hil_mocks LABELS unit)
  # Its own executable: it replaces the global operator new / delete.
  osteon_add_test(osteon_drivers_alloc_tests SOURCES drivers/alloc_test.cpp support/alloc_guard.cpp
    LIBS osteon::drivers osteon::hil_mocks LABELS unit)
  target_compile_options(osteon_drivers_alloc_tests PRIVATE -Wno-mismatched-new-delete)
  add_subdirectory(viz)
  add_subdirectory(registration)
  if(OSTEON_BUILD_APPS)
    osteon_add_test(osteon_bridge_tests SOURCES bridge/cia406_source_test.cpp bridge/recording_test.cpp bridge/pipeline_test.cpp
      bridge/config_test.cpp bridge/budget_test.cpp bridge/loop_thread_test.cpp
      LIBS osteon::bridge osteon::hil_mocks nlohmann_json::nlohmann_json LABELS unit)
    target_compile_definitions(osteon_bridge_tests PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    osteon_add_test(osteon_bridge_alloc_tests SOURCES bridge/alloc_test.cpp support/alloc_guard.cpp
      LIBS osteon::bridge osteon::hil_mocks LABELS unit)
    target_compile_options(osteon_bridge_alloc_tests PRIVATE -Wno-mismatched-new-delete)
    # sd_notify's socket protocol and the READY / WATCHDOG policy (the unit's Type=notify).
    osteon_add_test(osteon_service_notify_tests SOURCES bridge/service_notify_test.cpp
      LIBS osteon::bridge LABELS unit)
    add_subdirectory(cli)
    if(OSTEON_WITH_DDS AND NOT CMAKE_CROSSCOMPILING)
      add_subdirectory(dds)  # labels dds, host (README, "DDS")
    endif()
    if(NOT CMAKE_CROSSCOMPILING)
      add_subdirectory(web)  # label host: the operator page over loopback and in chromium
    endif()
    if(NOT CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
      add_subdirectory(hil)  # label hil: the QEMU VM (tests/hil/run-hil)
    endif()
  endif()
  add_subdirectory(consumer)
  add_subdirectory(embed)
  add_subdirectory(package)
endif()

if(OSTEON_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

if(OSTEON_BUILD_TESTS)
  # firmware_bridge: test names contain Dbc, Hid, Quadrature, Can (ctest -R <group>).
  osteon_add_test(osteon_firmware_bridge_tests
    SOURCES firmware_bridge/dbc_test.cpp firmware_bridge/can_decoder_test.cpp
            firmware_bridge/reference_protocol_test.cpp firmware_bridge/hid_test.cpp
            firmware_bridge/quadrature_test.cpp firmware_bridge/cia406_test.cpp
    LIBS osteon::firmware_bridge osteon::hil_mocks LABELS unit)
  target_compile_definitions(osteon_firmware_bridge_tests PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # Its own executable: it replaces the global operator new / delete.
  osteon_add_test(osteon_mannequin_tests SOURCES hil_mocks/mannequin_e2e_test.cpp hil_mocks/storm_test.cpp
    hil_mocks/seccomp_test.cpp support/seccomp_filter.cpp hil_mocks/recording_replay_test.cpp
    LIBS osteon::bridge osteon::hil_mocks osteon::firmware_bridge osteon::rt_core osteon::anatomy
         nlohmann_json::nlohmann_json LABELS unit)
  target_compile_definitions(osteon_mannequin_tests PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  osteon_add_test(osteon_pipeline_alloc_tests SOURCES hil_mocks/pipeline_alloc_test.cpp support/alloc_guard.cpp
    LIBS osteon::bridge osteon::hil_mocks osteon::firmware_bridge osteon::rt_core osteon::anatomy
         nlohmann_json::nlohmann_json LABELS unit)
  target_compile_definitions(osteon_pipeline_alloc_tests PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(osteon_pipeline_alloc_tests PRIVATE -Wno-mismatched-new-delete)
  osteon_add_test(osteon_firmware_bridge_alloc_tests SOURCES firmware_bridge/alloc_test.cpp support/alloc_guard.cpp
    LIBS osteon::firmware_bridge osteon::hil_mocks LABELS unit)
  target_compile_definitions(osteon_firmware_bridge_alloc_tests PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(osteon_firmware_bridge_alloc_tests PRIVATE -Wno-mismatched-new-delete)
endif()

if(OSTEON_BUILD_TESTS)
  # outputs: test names start with the output (PoseLines, Udp, Shm, OpenIGTLink; ctest -R Shm).
  # The C client of the shared memory is compiled as C (C99), linking only osteon::client.
  add_library(osteon_test_shm_client_reader STATIC outputs/shm_client_reader.c)
  set_source_files_properties(outputs/shm_client_reader.c PROPERTIES LANGUAGE C)
  set_target_properties(osteon_test_shm_client_reader PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF)
  target_link_libraries(osteon_test_shm_client_reader PUBLIC osteon::client)
  osteon_target_c_warnings(osteon_test_shm_client_reader)
  osteon_add_test(osteon_outputs_tests
    SOURCES outputs/output_test.cpp outputs/udp_test.cpp outputs/pose_lines_test.cpp outputs/shm_test.cpp
    LIBS osteon::outputs osteon::rt_core osteon::anatomy osteon_test_shm_client_reader nlohmann_json::nlohmann_json
    LABELS unit)
  # Its own executable: it replaces the global operator new / delete.
  osteon_add_test(osteon_outputs_alloc_tests SOURCES outputs/alloc_test.cpp support/alloc_guard.cpp
    LIBS osteon::outputs osteon::rt_core osteon::anatomy LABELS unit)
  target_compile_options(osteon_outputs_alloc_tests PRIVATE -Wno-mismatched-new-delete)
  if(OSTEON_WITH_OPENIGTLINK)
    # Native only (no libopenigtlink-dev for the cross targets): label host keeps the cross
    # builds' test counts equal to the native one.
    osteon_add_test(osteon_outputs_openigtlink_tests SOURCES outputs/openigtlink_test.cpp
      LIBS osteon::outputs osteon::rt_core osteon::anatomy ${OSTEON_OPENIGTLINK_LIBRARY} LABELS host)
    target_include_directories(osteon_outputs_openigtlink_tests SYSTEM PRIVATE ${OpenIGTLink_INCLUDE_DIRS})
  endif()
  if(OSTEON_WITH_OPENIGTLINK AND OSTEON_BUILD_APPS)
    # mock mannequin -> `osteon run` -> UDP / OpenIGTLink / shared memory, independent clients.
    osteon_add_test(osteon_e2e_tests SOURCES e2e/run_outputs_test.cpp
      LIBS osteon::bridge osteon::hil_mocks osteon_test_shm_client_reader ${OSTEON_OPENIGTLINK_LIBRARY} LABELS host)
    target_include_directories(osteon_e2e_tests SYSTEM PRIVATE ${OpenIGTLink_INCLUDE_DIRS})
    target_compile_definitions(osteon_e2e_tests PRIVATE OSTEON_EXE="$<TARGET_FILE:osteon>" OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    add_dependencies(osteon_e2e_tests osteon)
  endif()
  if(OSTEON_BUILD_APPS)
    # The soak run: label soak, excluded from the default test command (README: "Soak").
    # OSTEON_SOAK_SECONDS overrides its 600 s.
    add_executable(osteon_soak_tests soak/soak_test.cpp support/alloc_guard.cpp)
    target_link_libraries(osteon_soak_tests PRIVATE osteon::bridge osteon::hil_mocks GTest::gtest_main)
    target_compile_options(osteon_soak_tests PRIVATE -Wno-mismatched-new-delete)
    osteon_target_warnings(osteon_soak_tests)
    if(OSTEON_WITH_DDS)  # the DDS output joins the soak (in a network namespace of its own)
      target_link_libraries(osteon_soak_tests PRIVATE osteon::dds osteon_ros_tf_types CycloneDDS::ddsc)
      target_compile_definitions(osteon_soak_tests PRIVATE OSTEON_SOAK_DDS=1 OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    endif()
    add_test(NAME osteon_soak COMMAND osteon_soak_tests)
    set_tests_properties(osteon_soak PROPERTIES LABELS "soak" TIMEOUT 1500)
  endif()
endif()

if(OSTEON_BUILD_TESTS)
  # The libFuzzer harnesses marked REPLAY (tests/fuzz/targets.cmake), built with the normal
  # compiler and run on their seed corpus and recorded regressions: FuzzReplay.<input>.
  function(osteon_fuzz_target name)
    cmake_parse_arguments(F "REPLAY" "EXT" "SOURCES;LIBS" ${ARGN})
    if(NOT F_REPLAY)
      return()
    endif()
    list(TRANSFORM F_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/tests/fuzz/)
    add_executable(osteon_fuzz_replay_${name} ${F_SOURCES} ${PROJECT_SOURCE_DIR}/tests/fuzz/fuzz_replay_main.cpp)
    target_link_libraries(osteon_fuzz_replay_${name} PRIVATE ${F_LIBS})
    target_compile_definitions(osteon_fuzz_replay_${name} PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    osteon_target_warnings(osteon_fuzz_replay_${name})
    add_test(NAME FuzzReplay.${name} COMMAND osteon_fuzz_replay_${name}
      ${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/${name} ${PROJECT_SOURCE_DIR}/tests/fuzz/regressions/${name})
    set_tests_properties(FuzzReplay.${name} PROPERTIES LABELS unit TIMEOUT 120)
  endfunction()
  include(${PROJECT_SOURCE_DIR}/tests/fuzz/targets.cmake)
endif()

if(OSTEON_BUILD_TESTS)
  # The fault campaign (tests/faults): a bounded run in the unit suite, the program for long ones
  # (.ci/fault-campaign).
  add_library(osteon_fault_campaign STATIC faults/fault_campaign.cpp)
  target_link_libraries(osteon_fault_campaign PUBLIC osteon::bridge osteon::hil_mocks osteon::firmware_bridge
    osteon::rt_core osteon::anatomy nlohmann_json::nlohmann_json GTest::gtest)
  target_compile_definitions(osteon_fault_campaign PUBLIC OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  osteon_target_warnings(osteon_fault_campaign)
  osteon_add_test(osteon_fault_campaign_tests SOURCES faults/fault_campaign_test.cpp LIBS osteon_fault_campaign LABELS unit)
  add_executable(osteon_fault_campaign_run faults/fault_campaign_main.cpp)
  target_link_libraries(osteon_fault_campaign_run PRIVATE osteon_fault_campaign)
  osteon_target_warnings(osteon_fault_campaign_run)
endif()
