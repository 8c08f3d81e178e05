# Hardware in the loop (label hil): the real drivers against the real kernel inside a QEMU VM
# (run-hil). One fixture test builds the guest image (kernel and gpio-sim cached once per
# machine outside the build, see fetch-kernel), then one test per scenario boots it (~10 s).
# Native x86-64 builds only; the cross builds' counts leave label hil out anyway.
set(_hil ${CMAKE_CURRENT_SOURCE_DIR}/run-hil)
add_test(NAME hil.image COMMAND ${_hil} image ${PROJECT_BINARY_DIR})
set_tests_properties(hil.image PROPERTIES LABELS hil FIXTURES_SETUP hil_image TIMEOUT 1800)
foreach(scenario can can-fd can-link can-storm hid hid-storm hid-replug gpio mixed drivers)
  add_test(NAME hil.${scenario} COMMAND ${_hil} boot ${PROJECT_BINARY_DIR} ${scenario})
  set_tests_properties(hil.${scenario} PROPERTIES LABELS hil FIXTURES_REQUIRED hil_image TIMEOUT 150
    RESOURCE_LOCK hil_vm)
endforeach()

# The same scenarios on Debian's arm64 kernel (label hil-arm64): qemu-system-aarch64 -M virt -cpu
# cortex-a53 with the cross-aarch64 build's osteon, mock mannequin and drivers tests (run-hil
# --arch arm64).
# Registered here, in the native tree, run after the aarch64 build and its package (.ci/test's
# stage "hil-arm64"); the test presets and the test counts leave labels hil-arm64 and board-arm64 out.
set(OSTEON_CROSS_AARCH64_DIR "${PROJECT_SOURCE_DIR}/build/cross-aarch64" CACHE PATH
  "The cross-aarch64 build (osteon, osteon-mock-mannequin, osteon_drivers_tests and the arm64 package) the arm64 HIL and board tests use")
add_test(NAME hil-arm64.image COMMAND ${_hil} --arch arm64 image ${OSTEON_CROSS_AARCH64_DIR})
set_tests_properties(hil-arm64.image PROPERTIES LABELS hil-arm64 FIXTURES_SETUP hil_arm64_image TIMEOUT 1800)
foreach(scenario can can-fd can-link can-storm hid hid-storm hid-replug gpio mixed drivers)
  add_test(NAME hil-arm64.${scenario} COMMAND ${_hil} --arch arm64 boot ${OSTEON_CROSS_AARCH64_DIR} ${scenario})
  set_tests_properties(hil-arm64.${scenario} PROPERTIES LABELS hil-arm64 FIXTURES_REQUIRED hil_arm64_image TIMEOUT 200
    RESOURCE_LOCK hil_vm)
endforeach()

# The arm64 package on a booted board (label board-arm64): the cross-aarch64 build's
# osteon_<v>_arm64.deb (.ci/package cross-aarch64) installed with dpkg -i into a cached arm64
# Debian root with systemd (fetch-root-arm64; built on the first run, which the TIMEOUT covers),
# booted on Debian's arm64 kernel under qemu-system-aarch64, `systemctl enable --now osteon` and
# the checks from inside (board-test.sh); the verdict from the serial console (run-board).
add_test(NAME board-arm64.systemd COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-board ${OSTEON_CROSS_AARCH64_DIR})
set_tests_properties(board-arm64.systemd PROPERTIES LABELS board-arm64 TIMEOUT 1800 RESOURCE_LOCK hil_vm)
