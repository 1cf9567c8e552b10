# Wire <-> domain conversions. The dataset reader is a private dependency: only
# describe_dataset.cpp reads a Dataset, so a client links none of it.
lf_add_library(convert
  SOURCES convert.cpp describe_dataset.cpp
  DEPS lf::protocol lf::render lf::codec
  PRIVATE_DEPS lf::dataset)
