lf_add_test(scene SOURCES scene_test.cpp DEPS lf::scene)
