# Project-wide build settings: one warnings target every part links, the sanitizer switches, and
# the helper that registers a doctest suite with ctest.

add_library(lf_warnings INTERFACE)
add_library(lf::warnings ALIAS lf_warnings)
target_compile_options(lf_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wformat=2
  -Wimplicit-fallthrough)
# GCC 12 misreads Asio's coroutine frame allocator (its own operator new and delete) as a
# mismatched pair when coroutine lambdas are inlined.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(lf_warnings INTERFACE -Wno-mismatched-new-delete)
endif()
if(LF_WERROR)
  target_compile_options(lf_warnings INTERFACE -Werror)
endif()

# Floating-point results must not depend on which instruction set a kernel was compiled for: the
# renderer and its footprint computation have to agree bit for bit, so no FMA contraction.
add_compile_options(-ffp-contract=off)

if(LF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LF_FUZZ needs clang (libFuzzer)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(LF_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  # GCC documents that -fsanitize=address makes -Wmaybe-uninitialized report false positives;
  # GCC 12 reports one inside Beast's HTTP parser (an engaged boost::optional). The release build
  # keeps the warning.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()

# ThreadSanitizer has its own runtime, which cannot be linked with ASan's or libFuzzer's.
if(LF_TSAN)
  if(LF_SANITIZE OR LF_FUZZ)
    message(FATAL_ERROR "LF_TSAN cannot be combined with LF_SANITIZE or LF_FUZZ")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
  # This is GCC's TSan (Boost 1.74's Asio has coroutines only with GCC), which does not model
  # std::atomic_thread_fence and warns where it is used. Asio's fenced blocks around handler
  # calls are such fences; on Linux the scheduler's mutex already orders a handler's memory
  # between the threads that queue and run it, which TSan does see.
  add_compile_definitions(BOOST_ASIO_DISABLE_FENCED_BLOCK)
endif()

# lf_add_library(name SOURCES... DEPS...): a project library `lf_<name>` with alias `lf::<name>`;
# public includes are root-relative (`#include "render/footprint.h"`).
function(lf_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(lf_${name} STATIC ${ARG_SOURCES})
  add_library(lf::${name} ALIAS lf_${name})
  target_include_directories(lf_${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(lf_${name} PUBLIC ${ARG_DEPS} PRIVATE lf::warnings ${ARG_PRIVATE_DEPS})
endfunction()

# lf_add_program(name SOURCES... DEPS...): a command-line program, built into bin/ and installed.
function(lf_add_program name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE lf::warnings ${ARG_DEPS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()

# lf_add_test(name SOURCES... DEPS...): a doctest executable whose test cases each become a ctest
# test labelled with the suite's name. Tests run from the build directory; tests/testing finds the
# programs, the source tree and the shared data folder (see testing.h).
function(lf_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(test_${name} ${ARG_SOURCES})
  target_link_libraries(test_${name} PRIVATE lf::warnings lf::testing ${ARG_DEPS})
  set_target_properties(test_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  add_dependencies(test_suites test_${name})
  doctest_discover_tests(test_${name}
    TEST_PREFIX "${name}: "
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
    ADD_LABELS 0
    PROPERTIES LABELS ${name})
endfunction()
