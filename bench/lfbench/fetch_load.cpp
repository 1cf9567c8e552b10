// On-demand fetches measured: a tight load client for lfserver (pre-encoded GET_IMAGE requests, a
// sliding window of them per connection, replies counted from their headers, nothing copied),
// and wrk against nginx over the same tiles as files.
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

#include "common/error.h"
#include "common/file_io.h"
#include "lfbench/server_bench.h"
#include "protocol/frame_reader.h"

namespace lf::bench {

namespace asio = boost::asio;
namespace fs = std::filesystem;
namespace proto = protocol;
using asio::use_awaitable;
using asio::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

// IMAGE's fixed fields before its data: camera j, k, rect, encoding, crc32, data length.
constexpr std::size_t kImageFixedBytes = 21;

// The next complete frame from `reader`, or false when more bytes are needed; throws on a bad
// header.
bool next_frame(proto::FrameReader& reader, proto::FrameHeader& header) {
  const proto::HeaderStatus status = reader.next(header);
  if (status == proto::HeaderStatus::kNeedMore) return false;
  if (status != proto::HeaderStatus::kOk) throw Error("lfserver sent a malformed frame header");
  return true;
}

// Reads once from the socket into the reader.
asio::awaitable<void> read_some(tcp::socket& socket, proto::FrameReader& reader) {
  const std::span<std::uint8_t> space = reader.space();
  reader.filled(
      co_await socket.async_read_some(asio::buffer(space.data(), space.size()), use_awaitable));
}

std::string error_text(const proto::FrameHeader& header, std::span<const std::uint8_t> payload) {
  const proto::Decoded d = proto::decode_payload(header, payload);
  if (const auto* e = d.ok ? std::get_if<proto::ErrorReply>(&d.message) : nullptr) {
    return proto::to_string(e->code) + ": " + e->message;
  }
  return std::string("a ") + proto::name_of(header.type);
}

struct FetchShared {
  tcp::endpoint server;
  const std::vector<std::vector<std::uint8_t>>* requests;  // encoded GET_IMAGE frames, id 0
  int window = 1;
  LoadControl* control;
};

asio::awaitable<void> fetch_connection(const FetchShared& shared, std::size_t first,
                                       LoadCounters& counters, LogHistogram& latency_us) {
  LoadControl& control = *shared.control;
  tcp::socket socket(co_await asio::this_coro::executor);
  co_await socket.async_connect(shared.server, use_awaitable);
  socket.set_option(tcp::no_delay(true));
  proto::FrameReader reader(proto::kMaxPayloadBytes, 256 * 1024);
  proto::FrameHeader header;
  std::vector<std::uint8_t> out =
      proto::encode_frame(1, proto::Hello{1, 1, 0, "lfbench-fetch", ""});
  co_await asio::async_write(socket, asio::buffer(out), use_awaitable);
  while (!next_frame(reader, header)) co_await read_some(socket, reader);
  if (header.type != proto::Welcome::kType) {
    throw Error("lfserver answered HELLO with " + error_text(header, reader.payload()));
  }
  ++control.connected;

  // A sliding window: every reply that arrives sends the next request, all of one read's in one
  // write. Send times are kept per slot of the window, by request id.
  const std::vector<std::vector<std::uint8_t>>& requests = *shared.requests;
  const auto window = static_cast<std::size_t>(shared.window);
  std::vector<Clock::time_point> sent_at(window);
  std::vector<std::uint32_t> sent_id(window);
  std::uint32_t next_id = 2;
  std::size_t next = first % requests.size();
  std::size_t outstanding = 0;
  const auto queue_request = [&] {
    const std::vector<std::uint8_t>& frame = requests[next];
    const std::size_t at = out.size();
    out.insert(out.end(), frame.begin(), frame.end());
    for (int b = 0; b < 4; ++b)
      out[at + 8 + b] = static_cast<std::uint8_t>(next_id >> (8 * b));  // the request id
    sent_id[next_id % window] = next_id;
    sent_at[next_id % window] = Clock::now();
    ++next_id;
    next = next + 1 == requests.size() ? 0 : next + 1;
    ++outstanding;
  };
  out.clear();
  for (std::size_t i = 0; i < window; ++i) queue_request();
  co_await asio::async_write(socket, asio::buffer(out), use_awaitable);
  while (outstanding > 0) {
    co_await read_some(socket, reader);
    out.clear();
    const bool measuring = control.measuring.load(std::memory_order_relaxed);
    const bool stopping = control.stop.load(std::memory_order_relaxed);
    const auto now = Clock::now();
    while (next_frame(reader, header)) {
      if (header.type != proto::ImageData::kType || header.payload_length < kImageFixedBytes) {
        throw Error("lfserver answered GET_IMAGE with " + error_text(header, reader.payload()));
      }
      counters.add(header.payload_length - kImageFixedBytes,
                   proto::kHeaderBytes + header.payload_length);
      const std::size_t slot = header.request_id % window;
      if (measuring && sent_id[slot] == header.request_id) {
        latency_us.record(static_cast<std::uint64_t>(
            std::chrono::duration_cast<std::chrono::microseconds>(now - sent_at[slot]).count()));
      }
      --outstanding;
      if (!stopping) queue_request();
    }
    if (!out.empty()) co_await asio::async_write(socket, asio::buffer(out), use_awaitable);
  }
  socket.close();
}

}  // namespace

double mean_tile_bytes(const std::vector<StoredTile>& tiles) {
  double total = 0;
  for (const StoredTile& t : tiles) total += static_cast<double>(t.bytes.size());
  return total / static_cast<double>(tiles.size());
}

Measurement fetch_from_lfserver(const ServerBenchSettings& settings, const ServerUnderTest& server,
                                const std::vector<StoredTile>& tiles, int connections, int window) {
  std::vector<std::vector<std::uint8_t>> requests;
  for (const StoredTile& t : tiles) requests.push_back(proto::encode_frame(0, t.request));
  LoadControl control;
  const FetchShared shared{
      {asio::ip::address_v4::loopback(), server.port()}, &requests, window, &control};
  std::vector<LoadCounters> counters(static_cast<std::size_t>(connections));
  std::vector<LogHistogram> latencies(static_cast<std::size_t>(connections));
  const LoadRun run{connections, std::min(settings.client_threads, connections), settings.warmup_s,
                    static_cast<double>(settings.duration_s)};
  Measurement m = measure_load(
      run, counters, control,
      [&](asio::io_context& io, int c) {
        const std::size_t first =
            static_cast<std::size_t>(c) * tiles.size() / static_cast<std::size_t>(connections);
        spawn_connection(io, control,
                         fetch_connection(shared, first, counters[static_cast<std::size_t>(c)],
                                          latencies[static_cast<std::size_t>(c)]));
      },
      [&server] { return server.cpu(); });
  add_latencies(m, latencies);
  return m;
}

Measurement fetch_over_http(const ServerBenchSettings& settings, const ServerUnderTest& server,
                            const std::vector<StoredTile>& tiles, TilePaths which,
                            const fs::path& dir, int connections, int pipeline) {
  std::vector<std::string> paths;
  for (const StoredTile& t : tiles) paths.push_back(which == TilePaths::kFiles ? t.file : t.url);
  const fs::path script = fs::absolute(dir / ("wrk-pipeline-" + std::to_string(pipeline) + ".lua"));
  write_file_atomic(script, wrk_script(paths, pipeline));
  const int threads = std::min(settings.client_threads, connections);
  const CpuTime before = server.cpu();
  ChildProcess wrk(
      {settings.wrk.string(), "-t", std::to_string(threads), "-c", std::to_string(connections),
       "-d", std::to_string(settings.duration_s) + "s", "--timeout", "10s", "-s", script.string(),
       "http://127.0.0.1:" + std::to_string(server.port()) + "/"},
      dir / "wrk.log");
  const int status = wrk.wait();
  const CpuTime after = server.cpu();
  const std::string output = wrk.log();
  if (status != 0) throw Error("wrk failed (exit " + std::to_string(status) + "):\n" + output);
  const WrkResult r = parse_wrk_result(output);
  if (r.errors() > 0) {
    throw Error("wrk counted " + std::to_string(r.errors()) + " errors (" +
                std::to_string(r.status_errors) + " bad statuses):\n" + output);
  }
  Measurement m;
  m.requests = r.requests;
  m.seconds = r.duration_s;
  m.wire_bytes = r.bytes;
  // wrk does not see bodies apart from headers; every file is requested equally often.
  m.payload_bytes =
      static_cast<std::uint64_t>(static_cast<double>(r.requests) * mean_tile_bytes(tiles));
  m.server_cpu = after - before;
  m.client_cpu = wrk.final_cpu();
  m.latency_mean_us = r.latency_mean_us;
  m.latency_p50_us = r.latency_p50_us;
  m.latency_p99_us = r.latency_p99_us;
  return m;
}

}  // namespace lf::bench
