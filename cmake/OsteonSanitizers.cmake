# OSTEON_SANITIZE=address;undefined or thread: applied to every target of the build.
if(OSTEON_SANITIZE)
  list(JOIN OSTEON_SANITIZE "," _osteon_san)
  add_compile_options(-fsanitize=${_osteon_san} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${_osteon_san})
  add_compile_definitions(OSTEON_SANITIZED=1)
endif()
