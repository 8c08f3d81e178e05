# The Khronos glTF-Validator on `osteon export`'s files, with and without animation (label host:
# needs node and npm). The validator (npm package gltf-validator, pinned) is installed once into
# a cache folder outside the repository; without node, npm or the registry the test fails, and
# says why.
#   cmake -DOSTEON=... -DPOSES=... -DSCRIPT=validate.mjs -DWORK_DIR=... [-DNPM_CACHE=...] -P run_validator.cmake
set(version 2.0.0-dev.3.10)
if(NOT NPM_CACHE)
  if(DEFINED ENV{HOME})
    set(NPM_CACHE "$ENV{HOME}/.cache/osteon-npm")
  else()
    set(NPM_CACHE "/tmp/osteon-npm")
  endif()
endif()
find_program(NODE node)
find_program(NPM npm)
if(NOT NODE OR NOT NPM)
  message(FATAL_ERROR "glTF validation needs node and npm (Debian: apt-get install nodejs npm; "
                      "bash .ci/install-deps installs them)")
endif()

set(pkg "${NPM_CACHE}/node_modules/gltf-validator/package.json")
set(installed "")
if(EXISTS "${pkg}")
  file(READ "${pkg}" json)
  string(JSON installed ERROR_VARIABLE ignored GET "${json}" version)
endif()
if(NOT installed STREQUAL version)
  file(MAKE_DIRECTORY "${NPM_CACHE}")
  message(STATUS "installing gltf-validator@${version} into ${NPM_CACHE}")
  execute_process(COMMAND ${NPM} install --prefix "${NPM_CACHE}" --no-audit --no-fund --no-save
                          "gltf-validator@${version}"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 300)
  if(NOT rc EQUAL 0 OR NOT EXISTS "${pkg}")
    message(FATAL_ERROR "npm could not install gltf-validator@${version} into ${NPM_CACHE} "
                        "(is the npm registry reachable?): ${rc}\n${err}")
  endif()
endif()

file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")
set(still "${WORK_DIR}/builtin.glb")
set(animated "${WORK_DIR}/builtin-animated.glb")
foreach(args IN ITEMS "-o;${still}" "--poses;${POSES};-o;${animated}")
  execute_process(COMMAND ${OSTEON} export --builtin ${args} RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "osteon export --builtin ${args} failed (${rc}): ${err}")
  endif()
endforeach()
execute_process(COMMAND ${NODE} ${SCRIPT} "${NPM_CACHE}" "${still}" "${animated}" RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "glTF-Validator found errors (or could not run): ${rc}")
endif()
