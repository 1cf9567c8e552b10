lf_add_library(client
  SOURCES connection.cpp http_tiles.cpp models.cpp partitioned_tiles.cpp path.cpp predict.cpp room.cpp
          tile_cache.cpp tile_source.cpp
  DEPS lf::convert lf::protocol lf::render lf::codec lf::common lf::asio)
