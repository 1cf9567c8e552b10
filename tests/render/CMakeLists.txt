lf_add_test(render
  SOURCES fixture.cpp geometry_test.cpp reference_test.cpp render_test.cpp footprint_test.cpp stability_test.cpp tiled_test.cpp
  DEPS lf::render)
