# CPack pre-build script (CPACK_PRE_BUILD_SCRIPTS, cmake/OsteonPackaging.cmake): strips the debug
# information from the static libraries in the package's staging tree (CPACK_STRIP_FILES strips
# executables only), with the target's strip. Symbols stay: the archives remain linkable.
if(NOT CPACK_OSTEON_STRIP)
  message(STATUS "OsteonStripArchives: no strip program, archives keep their debug info")
  return()
endif()
file(GLOB_RECURSE archives "${CPACK_TEMPORARY_INSTALL_DIRECTORY}/*.a")
foreach(a IN LISTS archives)
  execute_process(COMMAND ${CPACK_OSTEON_STRIP} --strip-debug ${a} RESULT_VARIABLE rc)
  if(rc)
    message(FATAL_ERROR "OsteonStripArchives: ${CPACK_OSTEON_STRIP} --strip-debug ${a} failed (${rc})")
  endif()
endforeach()
list(LENGTH archives n)
message(STATUS "OsteonStripArchives: ${n} static libraries stripped of debug info")
