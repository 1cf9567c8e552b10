lf_add_test(dataset SOURCES dataset_test.cpp depth_test.cpp DEPS lf::dataset)
