# Every suite with the programs it runs (each suite's add_dependencies): what a sanitizer build
# needs to run them all (scripts/build --sanitize builds just this).
add_custom_target(test_suites)

# Test support shared by all suites: doctest's main and small helpers.
add_library(lf_testing STATIC testing/main.cpp testing/testing.cpp)
add_library(lf::testing ALIAS lf_testing)
target_include_directories(lf_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lf_testing PUBLIC doctest::doctest lf::common PRIVATE lf::warnings)
target_compile_definitions(lf_testing PRIVATE
  LF_TEST_BIN_DIR="${PROJECT_BINARY_DIR}/bin"
  LF_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  LF_TEST_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")

# A real lfserver process and blocking protocol connections, for integration tests.
add_library(lf_testing_server STATIC testing/server_harness.cpp testing/front_harness.cpp)
add_library(lf::testing_server ALIAS lf_testing_server)
target_link_libraries(lf_testing_server PUBLIC lf::testing lf::protocol lf::asio PRIVATE lf::dataset lf::warnings)

add_subdirectory(common)
add_subdirectory(codec)
add_subdirectory(render)
add_subdirectory(scene)
add_subdirectory(dataset)
add_subdirectory(acquire)
add_subdirectory(tools)
add_subdirectory(protocol)
add_subdirectory(auth)
add_subdirectory(fuzz)
add_subdirectory(server)
add_subdirectory(alloc)
add_subdirectory(client)
add_subdirectory(model)
add_subdirectory(bench)
# The browser's tests run once, in the release build: the sanitizers would instrument the server
# alone, at twice the time of a suite that is mostly Chromium's.
# So do the operations' tests (the install, HAProxy, nginx): they try the shipped files and the
# programs a user runs, not the server's code paths, which the other suites cover.
if(NOT LF_SANITIZE)
  add_subdirectory(viewer)
  add_subdirectory(operations)
endif()
