lf_add_test(dataset SOURCES dataset_test.cpp DEPS lf::dataset)
