# cmake -DNM=nm -DOBJECT=file.o -P check_no_weak_symbols.cmake
# Fails when OBJECT defines a weak or unique-global symbol (nm types W, V, u): an inline function
# or template instantiation the linker could pick for callers in other objects (see
# CMakeLists.txt: the AVX2 build of the fast path must not lend its code to baseline callers).
execute_process(COMMAND ${NM} --defined-only ${OBJECT} OUTPUT_VARIABLE symbols RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${NM} failed on ${OBJECT}")
endif()
string(REGEX MATCHALL "[^\n]* [WVu] [^\n]*" weak "${symbols}")
list(FILTER weak EXCLUDE REGEX " DW\\.ref\\.")  # the exception personality's address: data, not code
if(weak)
  string(REPLACE ";" "\n" weak "${weak}")
  message(FATAL_ERROR "${OBJECT}: weak symbols (inline code compiled for AVX2 that other objects could "
                      "link to):\n${weak}")
endif()
