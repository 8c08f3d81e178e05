# osteon::web: the operator page (README, "The operator page"). The server (Boost.Beast, Debian's
# libboost1.74-dev, header-only) is one source file, so its compile cost is paid once per
# configuration; the page (page/: HTML, CSS, JavaScript, no framework but three.js from Debian's
# libjs-three) is installed to ${datadir}/osteon/web and served from there.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
add_library(osteon_web src/server.cpp)
add_library(osteon::web ALIAS osteon_web)
set_target_properties(osteon_web PROPERTIES OUTPUT_NAME osteon_web POSITION_INDEPENDENT_CODE ON)
target_include_directories(osteon_web PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(osteon_web PUBLIC osteon::bridge PRIVATE Boost::headers Threads::Threads
  nlohmann_json::nlohmann_json fmt::fmt)
# Asio without its deprecated interfaces, and without a separately compiled Boost.System.
target_compile_definitions(osteon_web PRIVATE BOOST_ASIO_NO_DEPRECATED BOOST_BEAST_USE_STD_STRING_VIEW
  OSTEON_INSTALLED_WEB="${CMAKE_INSTALL_FULL_DATADIR}/osteon/web"
  OSTEON_SOURCE_WEB="${CMAKE_CURRENT_SOURCE_DIR}/page")
target_compile_features(osteon_web PUBLIC cxx_std_23)
osteon_target_warnings(osteon_web)
# The daemon's part, not an installed library: only the page is installed.
install(DIRECTORY page/ DESTINATION ${CMAKE_INSTALL_DATADIR}/osteon/web)
