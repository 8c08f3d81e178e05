# The operator page in a real browser (tests/web/browser_test.mjs): Debian's chromium, headless,
# software WebGL (SwiftShader), driven by playwright-core (npm, pinned; installed once into a
# cache folder outside the repository, as the glTF-Validator test does). The browser and the
# servers it talks to run in a network namespace this test creates (unshare -n, only lo up):
# nothing leaves the machine, and chromium's background connections have nowhere to go.
#   cmake -DOSTEON=... -DFIXTURE=... -DSCRIPT=browser_test.mjs -DWORK_DIR=... [-DNPM_CACHE=...] -P run_browser_tests.cmake
# The newest that runs on Debian 12's nodejs (18): 1.62 and later need node 20.
set(version 1.61.1)
if(NOT NPM_CACHE)
  if(DEFINED ENV{HOME})
    set(NPM_CACHE "$ENV{HOME}/.cache/osteon-npm/browser")
  else()
    set(NPM_CACHE "/tmp/osteon-npm/browser")
  endif()
endif()
find_program(NODE node)
find_program(NPM npm)
find_program(CHROMIUM chromium PATHS /usr/bin NO_DEFAULT_PATH)
find_program(UNSHARE unshare)
find_program(IP ip PATHS /usr/sbin /sbin /usr/bin)
if(NOT NODE OR NOT NPM OR NOT CHROMIUM OR NOT UNSHARE OR NOT IP)
  message(FATAL_ERROR "the browser tests need node, npm, /usr/bin/chromium, unshare and ip "
                      "(Debian: nodejs npm chromium util-linux iproute2; bash .ci/install-deps installs them)")
endif()
set(pkg "${NPM_CACHE}/node_modules/playwright-core/package.json")
set(installed "")
if(EXISTS "${pkg}")
  file(READ "${pkg}" json)
  string(JSON installed ERROR_VARIABLE ignored GET "${json}" version)
endif()
if(NOT installed STREQUAL version)
  file(MAKE_DIRECTORY "${NPM_CACHE}")
  message(STATUS "installing playwright-core@${version} into ${NPM_CACHE}")
  # playwright-core never downloads a browser by itself (it drives /usr/bin/chromium).
  execute_process(COMMAND ${NPM} install --prefix "${NPM_CACHE}" --no-audit --no-fund --no-save
                          "playwright-core@${version}"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 300)
  if(NOT rc EQUAL 0 OR NOT EXISTS "${pkg}")
    message(FATAL_ERROR "npm could not install playwright-core@${version} into ${NPM_CACHE} "
                        "(is the npm registry reachable?): ${rc}\n${err}")
  endif()
endif()
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")
execute_process(COMMAND ${UNSHARE} -n sh -c "\"$0\" link set lo up && exec \"$@\"" ${IP}
                        ${NODE} ${SCRIPT} "${NPM_CACHE}" ${CHROMIUM} ${OSTEON} ${FIXTURE} "${WORK_DIR}"
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "browser tests failed (${rc})")
endif()
