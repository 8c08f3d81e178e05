# The libFuzzer targets, one line each: osteon_fuzz_target(<input> SOURCES ... LIBS ... [EXT .x]
# [REPLAY]). Included twice: by tests/fuzz/CMakeLists.txt (preset fuzz: the libFuzzer executable
# osteon_fuzz_<input>) and by tests/CMakeLists.txt (every build with tests: for REPLAY targets a
# unit test FuzzReplay.<input> that runs the same harness on tests/fuzz/corpus/<input>/ and
# tests/fuzz/regressions/<input>/). Seed corpus: tests/fuzz/corpus/<input>/.
osteon_fuzz_target(obj SOURCES fuzz_mesh.cpp LIBS osteon::anatomy EXT ".obj")
osteon_fuzz_target(ply SOURCES fuzz_mesh.cpp LIBS osteon::anatomy EXT ".ply")
osteon_fuzz_target(stl SOURCES fuzz_mesh.cpp LIBS osteon::anatomy EXT ".stl")
osteon_fuzz_target(manifest SOURCES fuzz_manifest.cpp LIBS osteon::anatomy)
osteon_fuzz_target(recipe SOURCES fuzz_recipe.cpp LIBS osteon::anatomy)
osteon_fuzz_target(rig SOURCES fuzz_rig.cpp LIBS osteon::anatomy osteon::rt_core)
osteon_fuzz_target(calibration SOURCES fuzz_calibration.cpp LIBS osteon::rt_core)
osteon_fuzz_target(step SOURCES fuzz_step.cpp LIBS osteon::anatomy osteon::rt_core REPLAY)
osteon_fuzz_target(dbc SOURCES fuzz_dbc.cpp LIBS osteon::firmware_bridge REPLAY)
osteon_fuzz_target(hid_map SOURCES fuzz_hid_map.cpp LIBS osteon::firmware_bridge REPLAY)
osteon_fuzz_target(can_decode SOURCES fuzz_can_decode.cpp LIBS osteon::firmware_bridge REPLAY)
osteon_fuzz_target(hid_decode SOURCES fuzz_hid_decode.cpp LIBS osteon::firmware_bridge REPLAY)
osteon_fuzz_target(quadrature SOURCES fuzz_quadrature.cpp LIBS osteon::firmware_bridge REPLAY)
if(TARGET osteon_bridge)  # bridge/
  osteon_fuzz_target(mannequin_config SOURCES fuzz_mannequin_config.cpp LIBS osteon_bridge REPLAY)
endif()
if(TARGET osteon_bridge)  # the replay log readers (osteon run --record / osteon replay)
  osteon_fuzz_target(replay SOURCES fuzz_replay.cpp LIBS osteon_bridge REPLAY)
endif()
