# Hardware in the loop (label hil): the real drivers against the real kernel inside a QEMU VM
# (run-hil). One fixture test builds the guest image (kernel and gpio-sim cached once per
# machine outside the build, see fetch-kernel), then one test per scenario boots it (~10 s).
# Native x86-64 builds only; the cross builds' counts leave label hil out anyway.
set(_hil ${CMAKE_CURRENT_SOURCE_DIR}/run-hil)
add_test(NAME hil.image COMMAND ${_hil} image ${PROJECT_BINARY_DIR})
set_tests_properties(hil.image PROPERTIES LABELS hil FIXTURES_SETUP hil_image TIMEOUT 1800)
foreach(scenario can can-fd can-link hid hid-replug gpio mixed drivers)
  add_test(NAME hil.${scenario} COMMAND ${_hil} boot ${PROJECT_BINARY_DIR} ${scenario})
  set_tests_properties(hil.${scenario} PROPERTIES LABELS hil FIXTURES_REQUIRED hil_image TIMEOUT 150
    RESOURCE_LOCK hil_vm)
endforeach()
