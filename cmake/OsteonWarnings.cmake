# osteon_target_warnings(<target>): the project's warning set, errors only when
# OSTEON_WARNINGS_AS_ERRORS is ON (dev and CI presets), never forced on users.
function(osteon_target_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wnon-virtual-dtor
    -Wold-style-cast -Wno-missing-field-initializers -Wcast-align -Woverloaded-virtual -Wdouble-promotion)
  if(OSTEON_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# osteon_target_c_warnings(<target>): the same for C sources (without the C++-only flags).
function(osteon_target_c_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wcast-align -Wdouble-promotion
    -Wstrict-prototypes -Wmissing-prototypes)
  if(OSTEON_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
