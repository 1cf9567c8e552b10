# The allocation counter replaces the global operator new and delete: it is linked into this one
# executable only, which runs the server in its own process.
lf_add_test(alloc SOURCES alloc_test.cpp allocation_counter.cpp
  DEPS lf::testing_server lf::server lf::convert lf::protocol lf::dataset)
