lf_add_library(server
  SOURCES image_cache.cpp loop.cpp server.cpp session.cpp
  DEPS lf::dataset lf::render lf::protocol lf::codec lf::common spdlog::spdlog Threads::Threads)
# Asio is header-only; coroutines need C++20 and GCC's -fcoroutines (implied by C++20 in GCC 10+).
target_compile_definitions(lf_server PUBLIC BOOST_ASIO_NO_DEPRECATED)
