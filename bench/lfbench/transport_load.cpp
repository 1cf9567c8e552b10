// Stored tiles fetched by the client library (lf::client::TileSource), as an application would:
// over the protocol (ConnectionTileSource on a client::Connection) or over HTTP (HttpTileSource,
// to lfserver's HTTP listener or a cache in front of it). Unlike fetch_load.cpp's tight client,
// every answer is a StoredPart, its bytes received and owned by the caller.
#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/co_spawn.hpp>
#include <deque>

#include "client/http_tiles.h"
#include "client/tile_source.h"
#include "common/error.h"
#include "convert/convert.h"
#include "lfbench/server_bench.h"

namespace lf::bench {

namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

namespace {

protocol::ImageEncoding wire_encoding(const Dataset& dataset) {
  return convert::wire_encoding(dataset.spec().encoding);
}

struct SourceShared {
  const ServerUnderTest* server;
  Transport transport;
  const std::vector<StoredTile>* tiles;
  std::string dataset;  // as served
  SlabGeometry geometry;
  TileGrid grid;
  protocol::ImageEncoding encoding;
  int window = 1;
  LoadControl* control;
};

// One source keeping `window` requests in flight, cycling through every tile from `first`; each
// answer received (in the order asked) sends the next request.
asio::awaitable<void> source_load(asio::io_context& io, const SourceShared& shared,
                                  std::size_t first, LoadCounters& counters,
                                  LogHistogram& latency_us) {
  const milliseconds timeout(10000);
  std::shared_ptr<client::Connection> connection;
  std::unique_ptr<client::TileSource> source;
  if (shared.transport == Transport::kProtocol) {
    connection = std::make_shared<client::Connection>(io);
    co_await connection->open("127.0.0.1", shared.server->port(), "lfbench-transports", "",
                              timeout);
    source = std::make_unique<client::ConnectionTileSource>(*connection, shared.dataset,
                                                            shared.geometry, shared.grid);
  } else {
    client::HttpTileOptions o;
    o.servers = {{"127.0.0.1", shared.transport == Transport::kHttpDirect
                                   ? shared.server->http_port()
                                   : shared.server->port()}};
    o.dataset = shared.dataset;
    o.pipeline = shared.window;
    o.timeout = timeout;
    source =
        co_await client::HttpTileSource::open(io, o, shared.geometry, shared.grid, shared.encoding);
  }
  LoadControl& control = *shared.control;
  ++control.connected;
  const std::vector<StoredTile>& tiles = *shared.tiles;
  std::size_t next = first % tiles.size();
  struct Asked {
    client::TileSource::Ticket ticket;
    Clock::time_point at;
  };
  std::deque<Asked> in_flight;
  const auto ask = [&] {
    const StoredTile& t = tiles[next];
    in_flight.push_back({source->request({t.camera, t.tile}), Clock::now()});
    next = next + 1 == tiles.size() ? 0 : next + 1;
  };
  for (int i = 0; i < shared.window; ++i) ask();
  while (!in_flight.empty()) {
    const Asked asked = in_flight.front();
    in_flight.pop_front();
    const client::StoredPart part = co_await source->receive(asked.ticket, timeout);
    counters.add(part.bytes.size(), part.wire_bytes);
    if (control.measuring.load(std::memory_order_relaxed)) {
      latency_us.record(static_cast<std::uint64_t>(
          std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - asked.at).count()));
    }
    if (!control.stop.load(std::memory_order_relaxed)) ask();
  }
  source.reset();
  if (connection) connection->close();
}

}  // namespace

std::string to_string(Transport t) {
  switch (t) {
    case Transport::kProtocol:
      return "protocol";
    case Transport::kHttpDirect:
      return "HTTP";
    case Transport::kHttpCache:
      return "HTTP (nginx cache)";
  }
  return "?";
}

void warm_tile_cache(const ServerUnderTest& cache, const Dataset& dataset,
                     const std::string& served_name, const std::vector<StoredTile>& tiles) {
  asio::io_context io;
  std::exception_ptr failure;
  asio::co_spawn(
      io,
      [&]() -> asio::awaitable<void> {
        client::HttpTileOptions o;
        o.servers = {{"127.0.0.1", cache.port()}};
        o.dataset = served_name;
        auto source = co_await client::HttpTileSource::open(
            io, o, dataset.geometry(), dataset.tile_grid(), wire_encoding(dataset));
        std::deque<client::TileSource::Ticket> in_flight;
        for (std::size_t next = 0; next < tiles.size() || !in_flight.empty();) {
          while (next < tiles.size() && in_flight.size() < 16) {
            in_flight.push_back(source->request({tiles[next].camera, tiles[next].tile}));
            ++next;
          }
          co_await source->receive(in_flight.front(), milliseconds(10000));
          in_flight.pop_front();
        }
      },
      [&](std::exception_ptr e) { failure = e; });
  io.run();
  if (failure) std::rethrow_exception(failure);
}

Measurement fetch_with_tile_sources(const ServerBenchSettings& settings,
                                    const ServerUnderTest& server, Transport transport,
                                    const Dataset& dataset, const std::string& served_name,
                                    const std::vector<StoredTile>& tiles, int sources, int window) {
  LoadControl control;
  const SourceShared shared{&server,
                            transport,
                            &tiles,
                            served_name,
                            dataset.geometry(),
                            dataset.tile_grid(),
                            wire_encoding(dataset),
                            window,
                            &control};
  std::vector<LoadCounters> counters(static_cast<std::size_t>(sources));
  std::vector<LogHistogram> latencies(static_cast<std::size_t>(sources));
  const LoadRun run{sources, std::min(settings.client_threads, sources), settings.warmup_s,
                    static_cast<double>(settings.duration_s)};
  Measurement m = measure_load(
      run, counters, control,
      [&](asio::io_context& io, int c) {
        const std::size_t first =
            static_cast<std::size_t>(c) * tiles.size() / static_cast<std::size_t>(sources);
        spawn_connection(io, control,
                         source_load(io, shared, first, counters[static_cast<std::size_t>(c)],
                                     latencies[static_cast<std::size_t>(c)]));
      },
      [&server] { return server.cpu(); });
  add_latencies(m, latencies);
  return m;
}

}  // namespace lf::bench
