cmake_minimum_required(VERSION 3.20)
project(lightfield_serve VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(LF_WERROR "Treat compiler warnings as errors" OFF)
option(LF_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LF_TSAN "Build with ThreadSanitizer (not with LF_SANITIZE or LF_FUZZ)" OFF)
option(LF_BUILD_TESTS "Build the doctest suites" ON)
option(LF_FUZZ "Build the libFuzzer targets (clang only; instruments everything for coverage)" OFF)
option(LF_IO_URING "Asio's io_uring backend instead of epoll for every socket and timer (Boost 1.78 or later, liburing)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(LfHelpers)

find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
# Everything that uses Asio links this: Boost's headers, threads, and no deprecated Asio names.
add_library(lf_asio INTERFACE)
add_library(lf::asio ALIAS lf_asio)
target_link_libraries(lf_asio INTERFACE Boost::headers Threads::Threads)
target_compile_definitions(lf_asio INTERFACE BOOST_ASIO_NO_DEPRECATED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto SSL)
# Asio's TLS streams (the server's TLS listener, the client's TLS connections) need libssl.
target_link_libraries(lf_asio INTERFACE OpenSSL::SSL)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
# The io_uring backend is Asio's choice for the whole program (every target that uses Asio links
# lf_asio), so that no two parts disagree on what a socket is.
if(LF_IO_URING)
  if(Boost_VERSION VERSION_LESS 1.78)
    message(FATAL_ERROR "LF_IO_URING needs Boost 1.78 or later (Asio's io_uring backend); found "
                        "Boost ${Boost_VERSION}")
  endif()
  pkg_check_modules(LIBURING REQUIRED IMPORTED_TARGET liburing)
  target_compile_definitions(lf_asio INTERFACE BOOST_ASIO_HAS_IO_URING BOOST_ASIO_DISABLE_EPOLL)
  target_link_libraries(lf_asio INTERFACE PkgConfig::LIBURING)
endif()

add_subdirectory(src/common)
add_subdirectory(src/codec)
add_subdirectory(src/render)
add_subdirectory(src/scene)
add_subdirectory(src/dataset)
add_subdirectory(src/acquire)
add_subdirectory(src/protocol)
add_subdirectory(src/convert)
add_subdirectory(src/auth)
add_subdirectory(src/server)
add_subdirectory(src/client)
add_subdirectory(src/model)
add_subdirectory(tools)
add_subdirectory(loadgen)
add_subdirectory(bench)

# The browser viewer's files beside the programs (build/web, where lfserver looks by default),
# with the navigation paths it replays; copied afresh by every build.
add_custom_target(viewer_files ALL
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${PROJECT_BINARY_DIR}/web
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${PROJECT_SOURCE_DIR}/web ${PROJECT_BINARY_DIR}/web
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${PROJECT_SOURCE_DIR}/configs/paths ${PROJECT_BINARY_DIR}/web/paths
  COMMENT "The viewer's files into ${PROJECT_BINARY_DIR}/web")

# `cmake --install`: the programs (lf_add_program), the viewer's files where lfserver looks for
# them (share/lightfield-serve/web), the configuration in /etc/lightfield-serve (its dataset line
# pointing at the service's state directory), the systemd unit, the documentation and the
# HAProxy and nginx examples. docs/operations.md says how to use them.
set(LF_SYSTEMD_UNIT_DIR "${CMAKE_INSTALL_PREFIX}/lib/systemd/system" CACHE PATH
    "Where cmake --install puts lfserver.service")
set(LF_INSTALL_BINDIR "${CMAKE_INSTALL_FULL_BINDIR}")
set(LF_INSTALL_SYSCONFDIR "${CMAKE_INSTALL_FULL_SYSCONFDIR}")
set(LF_INSTALL_DOCDIR "${CMAKE_INSTALL_FULL_DATAROOTDIR}/doc/lightfield-serve")
configure_file(configs/lfserver.service.in ${PROJECT_BINARY_DIR}/install/lfserver.service @ONLY)
file(READ configs/server.ini server_ini)
string(REPLACE "dataset = out/datasets/default" "dataset = /var/lib/lightfield-serve/datasets/default"
       server_ini "${server_ini}")
file(WRITE ${PROJECT_BINARY_DIR}/install/server.ini "${server_ini}")
install(DIRECTORY web/ DESTINATION ${CMAKE_INSTALL_DATADIR}/lightfield-serve/web)
install(DIRECTORY configs/paths/ DESTINATION ${CMAKE_INSTALL_DATADIR}/lightfield-serve/web/paths)
install(FILES ${PROJECT_BINARY_DIR}/install/server.ini
        DESTINATION ${LF_INSTALL_SYSCONFDIR}/lightfield-serve)
install(FILES ${PROJECT_BINARY_DIR}/install/lfserver.service DESTINATION ${LF_SYSTEMD_UNIT_DIR})
install(DIRECTORY docs/ DESTINATION ${LF_INSTALL_DOCDIR})
install(FILES configs/haproxy.cfg configs/nginx-tile-cache.conf configs/partition.example.json
        DESTINATION ${LF_INSTALL_DOCDIR}/examples)

if(LF_BUILD_TESTS)
  enable_testing()
  find_package(doctest REQUIRED)
  include(doctest)
  add_subdirectory(tests)
endif()
