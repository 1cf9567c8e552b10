// On-demand fetches measured: a tight load client for lfserver (pre-encoded GET_IMAGE requests, a
// sliding window of them per connection, replies counted from their headers, nothing copied),
// and wrk against nginx over the same tiles as files.
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>
#include <cstring>

#include "common/error.h"
#include "common/file_io.h"
#include "lfbench/server_bench.h"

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

// Frames parsed out of one receive buffer as they complete.
class FrameReader {
 public:
  FrameReader() : buffer_(256 * 1024) {}

  // The next complete frame's header (and its payload, at payload()), or false when more bytes
  // are needed. Throws lf::Error on a bad header.
  bool next(proto::FrameHeader& header) {
    const std::span<const std::uint8_t> have(buffer_.data() + begin_, end_ - begin_);
    const proto::HeaderStatus status = proto::parse_header(have, header);
    if (status == proto::HeaderStatus::kNeedMore) return false;
    if (status != proto::HeaderStatus::kOk) throw Error("lfserver sent a malformed frame header");
    const std::size_t size = proto::kHeaderBytes + header.payload_length;
    if (have.size() < size) {
      if (begin_ + size > buffer_.size()) {
        // Not enough room after it: move it to the front, and make the buffer big enough.
        compact();
        if (size > buffer_.size()) buffer_.resize(size);
      }
      return false;
    }
    payload_ = have.subspan(proto::kHeaderBytes, header.payload_length);
    begin_ += size;
    return true;
  }
  std::span<const std::uint8_t> payload() const { return payload_; }

  // Room for the next read, after the frames already taken.
  asio::mutable_buffer space() {
    if (begin_ == end_) begin_ = end_ = 0;
    if (begin_ > 0 && buffer_.size() - end_ < buffer_.size() / 4) compact();
    return asio::buffer(buffer_.data() + end_, buffer_.size() - end_);
  }
  void filled(std::size_t n) { end_ += n; }

 private:
  void compact() {
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }

  std::vector<std::uint8_t> buffer_;
  std::size_t begin_ = 0, end_ = 0;
  std::span<const std::uint8_t> payload_;
};

std::string error_text(const proto::FrameHeader& header, std::span<const std::uint8_t> payload) {
  const proto::Decoded d = proto::decode_payload(header, payload);
  if (const auto* e = d.ok ? std::get_if<proto::ErrorReply>(&d.message) : nullptr) {
    return proto::to_string(e->code) + ": " + e->message;
  }
  return std::string("a ") + proto::name_of(static_cast<proto::MessageType>(header.type));
}

struct FetchShared {
  tcp::endpoint server;
  const std::vector<std::vector<std::uint8_t>>* requests;  // encoded GET_IMAGE frames, id 0
  int window = 1;
  LoadControl* control;
};

asio::awaitable<void> fetch_connection(const FetchShared& shared, std::size_t first, LoadCounters& counters,
                                       LogHistogram& latency_us) {
  LoadControl& control = *shared.control;
  tcp::socket socket(co_await asio::this_coro::executor);
  co_await socket.async_connect(shared.server, use_awaitable);
  socket.set_option(tcp::no_delay(true));
  FrameReader reader;
  proto::FrameHeader header;
  std::vector<std::uint8_t> out = proto::encode_frame(1, proto::Hello{1, 1, 0, "lfbench-fetch", ""});
  co_await asio::async_write(socket, asio::buffer(out), use_awaitable);
  while (!reader.next(header)) reader.filled(co_await socket.async_read_some(reader.space(), use_awaitable));
  if (header.type != static_cast<std::uint8_t>(proto::MessageType::kWelcome)) {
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
    for (int b = 0; b < 4; ++b) out[at + 8 + b] = static_cast<std::uint8_t>(next_id >> (8 * b));  // the request id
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
    reader.filled(co_await socket.async_read_some(reader.space(), use_awaitable));
    out.clear();
    const bool measuring = control.measuring.load(std::memory_order_relaxed);
    const bool stopping = control.stop.load(std::memory_order_relaxed);
    const auto now = Clock::now();
    while (reader.next(header)) {
      if (header.type != static_cast<std::uint8_t>(proto::MessageType::kImage) ||
          header.payload_length < kImageFixedBytes) {
        throw Error("lfserver answered GET_IMAGE with " + error_text(header, reader.payload()));
      }
      counters.add(header.payload_length - kImageFixedBytes, proto::kHeaderBytes + header.payload_length);
      const std::size_t slot = header.request_id % window;
      if (measuring && sent_id[slot] == header.request_id) {
        latency_us.record(static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(now - sent_at[slot]).count()));
      }
      --outstanding;
      if (!stopping) queue_request();
    }
    if (!out.empty()) co_await asio::async_write(socket, asio::buffer(out), use_awaitable);
  }
  socket.close();
}

double mean_bytes(const std::vector<StoredTile>& tiles) {
  double total = 0;
  for (const StoredTile& t : tiles) total += static_cast<double>(t.bytes.size());
  return total / static_cast<double>(tiles.size());
}

}  // namespace

Measurement fetch_from_lfserver(const ServerBenchSettings& settings, const ServerUnderTest& server,
                                const std::vector<StoredTile>& tiles, int connections, int window) {
  std::vector<std::vector<std::uint8_t>> requests;
  for (const StoredTile& t : tiles) requests.push_back(proto::encode_frame(0, t.request));
  LoadControl control;
  const FetchShared shared{{asio::ip::address_v4::loopback(), server.port()}, &requests, window, &control};
  std::vector<LoadCounters> counters(static_cast<std::size_t>(connections));
  std::vector<LogHistogram> latencies(static_cast<std::size_t>(connections));
  const LoadRun run{connections, std::min(settings.client_threads, connections), settings.warmup_s,
                    static_cast<double>(settings.duration_s)};
  Measurement m = measure_load(
      run, counters, control,
      [&](asio::io_context& io, int c) {
        const std::size_t first = static_cast<std::size_t>(c) * tiles.size() / static_cast<std::size_t>(connections);
        spawn_connection(io, control, fetch_connection(shared, first, counters[static_cast<std::size_t>(c)], latencies[static_cast<std::size_t>(c)]));
      },
      [&server] { return server.cpu(); });
  add_latencies(m, latencies);
  return m;
}

Measurement fetch_from_nginx(const ServerBenchSettings& settings, const ServerUnderTest& server,
                             const std::vector<StoredTile>& tiles, const fs::path& dir, int connections, int pipeline) {
  std::vector<std::string> paths;
  for (const StoredTile& t : tiles) paths.push_back(t.file);
  const fs::path script = fs::absolute(dir / ("wrk-pipeline-" + std::to_string(pipeline) + ".lua"));
  write_file_atomic(script, wrk_script(paths, pipeline));
  const int threads = std::min(settings.client_threads, connections);
  const CpuTime before = server.cpu();
  ChildProcess wrk({settings.wrk.string(), "-t", std::to_string(threads), "-c", std::to_string(connections), "-d",
                    std::to_string(settings.duration_s) + "s", "--timeout", "10s", "-s", script.string(),
                    "http://127.0.0.1:" + std::to_string(server.port()) + "/"},
                   dir / "wrk.log");
  const int status = wrk.wait();
  const CpuTime after = server.cpu();
  const std::string output = wrk.log();
  if (status != 0) throw Error("wrk failed (exit " + std::to_string(status) + "):\n" + output);
  const WrkResult r = parse_wrk_result(output);
  if (r.errors() > 0) {
    throw Error("wrk counted " + std::to_string(r.errors()) + " errors against nginx (" +
                std::to_string(r.status_errors) + " bad statuses):\n" + output);
  }
  Measurement m;
  m.requests = r.requests;
  m.seconds = r.duration_s;
  m.wire_bytes = r.bytes;
  // wrk does not see bodies apart from headers; every file is requested equally often.
  m.payload_bytes = static_cast<std::uint64_t>(static_cast<double>(r.requests) * mean_bytes(tiles));
  m.server_cpu = after - before;
  m.client_cpu = wrk.final_cpu();
  m.latency_mean_us = r.latency_mean_us;
  m.latency_p50_us = r.latency_p50_us;
  m.latency_p99_us = r.latency_p99_us;
  return m;
}

}  // namespace lf::bench
