lf_add_library(client
  SOURCES connection.cpp models.cpp path.cpp predict.cpp tile_cache.cpp
  DEPS lf::protocol lf::render lf::dataset lf::codec lf::common Threads::Threads)
target_compile_definitions(lf_client PUBLIC BOOST_ASIO_NO_DEPRECATED)
