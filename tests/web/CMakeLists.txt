# The operator page (osteon::web). Host only (label host), native builds only: the server over
# loopback from plain sockets (osteon_web_tests, also under ThreadSanitizer), and the page in
# Debian's chromium, headless, driven by playwright-core from npm (osteon_web_browser), inside a
# network namespace of its own (unshare -n, only lo up).
osteon_add_test(osteon_web_tests SOURCES web_test.cpp
  LIBS osteon::web osteon::bridge osteon::hil_mocks LABELS host)
# The browser tests once per CI run: in the dev build only (not under the sanitizers).
if(OSTEON_SANITIZE)
  return()
endif()
add_executable(osteon_web_fixture web_fixture.cpp)
target_link_libraries(osteon_web_fixture PRIVATE osteon::web osteon::bridge osteon::hil_mocks)
osteon_target_warnings(osteon_web_fixture)
add_test(NAME osteon_web_browser
  COMMAND ${CMAKE_COMMAND}
    -DOSTEON=$<TARGET_FILE:osteon>
    -DFIXTURE=$<TARGET_FILE:osteon_web_fixture>
    -DSCRIPT=${CMAKE_CURRENT_SOURCE_DIR}/browser_test.mjs
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/browser
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_browser_tests.cmake)
# Alone (RUN_SERIAL): its stale-joint check times the page against the wall clock (within 1.5 s
# of the 50 ms timeout), and beside another test at -j2 (some run real-time threads, e.g. the CLI
# bench at SCHED_FIFO) chromium and the fixture were once starved for 3 s.
set_tests_properties(osteon_web_browser PROPERTIES LABELS "host" TIMEOUT 300 RUN_SERIAL TRUE)
