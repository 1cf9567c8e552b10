lf_add_test(render
  SOURCES fixture.cpp geometry_test.cpp reference_test.cpp render_test.cpp footprint_test.cpp stability_test.cpp tiled_test.cpp
          ycc_test.cpp focus_test.cpp depth_corrected_test.cpp depth_footprint_test.cpp
  DEPS lf::render lf::codec)

# The vector loops' objects, checked with nm (x86-64 only, where they exist).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(isa_test "render: the vector loops' objects share no code with the rest of the program")
  add_test(NAME "${isa_test}"
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} "-DOBJECTS=$<JOIN:$<TARGET_OBJECTS:lf_render>,|>"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/isa_symbols.cmake)
  set_tests_properties("${isa_test}" PROPERTIES LABELS render)
endif()
