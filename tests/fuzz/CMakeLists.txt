# libFuzzer targets (clang: cmake --preset fuzz). Executables are named osteon_fuzz_<input>;
# the list is targets.cmake; seed corpora live in tests/fuzz/corpus/<input>/. .ci/fuzz builds
# the target osteon_fuzzers (all of them) and runs each for a fixed time.
add_custom_target(osteon_fuzzers)
function(osteon_fuzz_target name)
  cmake_parse_arguments(F "REPLAY" "EXT" "SOURCES;LIBS" ${ARGN})
  add_executable(osteon_fuzz_${name} ${F_SOURCES})
  target_link_libraries(osteon_fuzz_${name} PRIVATE ${F_LIBS})
  target_compile_options(osteon_fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(osteon_fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(osteon_fuzz_${name} PRIVATE OSTEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(F_EXT)
    target_compile_definitions(osteon_fuzz_${name} PRIVATE OSTEON_FUZZ_EXT="${F_EXT}")
  endif()
  add_dependencies(osteon_fuzzers osteon_fuzz_${name})
endfunction()
include(targets.cmake)
