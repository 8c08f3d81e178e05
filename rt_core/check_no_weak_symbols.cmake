# cmake -DNM=nm -DOBJECT=file.o -P check_no_weak_symbols.cmake
# Fails when OBJECT defines a weak or unique-global symbol (nm types W, V, u): an inline function
# or template instantiation the linker could pick for callers in other objects; or a dynamic
# initializer, which runs at load time on every CPU (see CMakeLists.txt: the AVX2 build of the
# fast path must not run, or lend its code to, baseline callers).
execute_process(COMMAND ${NM} --defined-only ${OBJECT} OUTPUT_VARIABLE symbols RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${NM} failed on ${OBJECT}")
endif()
string(REGEX MATCHALL "[^\n]* [WVu] [^\n]*" weak "${symbols}")
list(FILTER weak EXCLUDE REGEX " DW\\.ref\\.")  # the exception personality's address: data, not code
# A dynamic initializer (GCC and clang name it _GLOBAL__sub_I_...; the sanitizers' own module
# constructors, priority 99 in GCC, asan.module_ctor in clang, are scalar and allowed).
string(REGEX MATCHALL "[^\n]* [tT] _GLOBAL__sub_I_[^\n]*" init "${symbols}")
list(FILTER init EXCLUDE REGEX "_GLOBAL__sub_I_00099_")
list(APPEND weak ${init})
if(weak)
  string(REPLACE ";" "\n" weak "${weak}")
  message(FATAL_ERROR "${OBJECT}: weak symbols or a dynamic initializer (code compiled for AVX2 that "
                      "other objects could link to, or that runs at load time):\n${weak}")
endif()
