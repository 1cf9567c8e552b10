lf_add_library(server
  SOURCES access.cpp connection.cpp dataset_routes.cpp frame_render.cpp handlers.cpp http_routes.cpp http_session.cpp image_cache.cpp loop.cpp metrics.cpp partition_map.cpp room_handlers.cpp rooms.cpp server.cpp subject_limits.cpp tile_store.cpp
          static_files.cpp tcp_session.cpp websocket_session.cpp
  DEPS lf::auth lf::convert lf::dataset lf::render lf::protocol lf::codec lf::common lf::asio spdlog::spdlog)
