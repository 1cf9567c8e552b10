# Test support shared by all suites: doctest's main and small helpers.
add_library(lf_testing STATIC testing/main.cpp testing/testing.cpp)
add_library(lf::testing ALIAS lf_testing)
target_include_directories(lf_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lf_testing PUBLIC doctest::doctest lf::common PRIVATE lf::warnings)

add_subdirectory(common)
add_subdirectory(codec)
add_subdirectory(render)
add_subdirectory(scene)
add_subdirectory(dataset)
add_subdirectory(acquire)
add_subdirectory(tools)
add_subdirectory(bench)
