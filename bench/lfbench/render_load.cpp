// Remote renders measured: closed-loop connections of the project's client sending RENDER for the
// thesis's path, with each FRAME's own account of where the server's time went; and the JPEG
// frames' error against the raw ones.

#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/co_spawn.hpp>

#include "client/connection.h"
#include "client/models.h"
#include "client/path.h"
#include "codec/jpeg.h"
#include "common/error.h"
#include "common/image_metrics.h"
#include "common/stats.h"
#include "lfbench/server_bench.h"

namespace lf::bench {

namespace asio = boost::asio;
namespace proto = protocol;
using Clock = std::chrono::steady_clock;

namespace {

struct FrameTimes {
  std::vector<double> queued, cache, render, encode;
};

struct RenderShared {
  std::uint16_t port = 0;
  std::string dataset;
  const std::vector<Viewer>* viewers;
  client::ModelOptions options;
  LoadControl* control;
};

asio::awaitable<void> render_connection(asio::io_context& io, const RenderShared& shared,
                                        std::size_t first, LoadCounters& counters,
                                        LogHistogram& latency_us, FrameTimes& times) {
  LoadControl& control = *shared.control;
  auto connection = std::make_shared<client::Connection>(io);
  co_await connection->open("127.0.0.1", shared.port, "lfbench-render", "",
                            std::chrono::seconds(10));
  ++control.connected;
  const std::vector<Viewer>& viewers = *shared.viewers;
  for (std::size_t k = first; !control.stop.load(std::memory_order_relaxed); ++k) {
    const auto start = Clock::now();
    const std::uint32_t id = connection->send(convert::render_request(
        shared.dataset, viewers[k % viewers.size()], shared.options.scheme, shared.options.frame));
    const client::Reply reply = co_await connection->receive(id, std::chrono::seconds(60));
    connection->forget(id);
    const auto* frame = std::get_if<proto::Frame>(&reply.message);
    if (frame == nullptr) {
      const auto* e = std::get_if<proto::ErrorReply>(&reply.message);
      throw Error("lfserver answered RENDER with " +
                  (e ? proto::to_string(e->code) + ": " + e->message
                     : std::string(proto::name_of(proto::type_of(reply.message)))));
    }
    counters.add(frame->data.size(), reply.wire_bytes());
    if (control.measuring.load(std::memory_order_relaxed)) {
      latency_us.record(static_cast<std::uint64_t>(
          std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - start).count()));
      times.queued.push_back(frame->queued_us);
      times.cache.push_back(frame->cache_us);
      times.render.push_back(frame->render_us);
      times.encode.push_back(frame->encode_us);
    }
  }
  connection->close();
}

double median_of(const std::vector<FrameTimes>& all, std::vector<double> FrameTimes::*field) {
  std::vector<double> values;
  for (const FrameTimes& t : all) values.insert(values.end(), (t.*field).begin(), (t.*field).end());
  return values.empty() ? 0.0 : percentile(std::move(values), 50);
}

}  // namespace

RenderMeasurement render_on_lfserver(const ServerBenchSettings& settings,
                                     const ServerUnderTest& server, const Dataset& dataset,
                                     const std::string& served_name, int size,
                                     proto::ImageEncoding encoding, int connections) {
  std::vector<Viewer> viewers;
  for (const client::PathPoint& p : client::thesis_path().points)
    viewers.push_back(client::viewer_at(dataset.geometry(), p, size, size));
  LoadControl control;
  RenderShared shared{server.port(), served_name, &viewers, {}, &control};
  shared.options.frame = {
      .encoding = encoding, .jpeg_quality = 90, .subsampling = proto::Subsampling::k420};
  std::vector<LoadCounters> counters(static_cast<std::size_t>(connections));
  std::vector<LogHistogram> latencies(static_cast<std::size_t>(connections));
  std::vector<FrameTimes> times(static_cast<std::size_t>(connections));
  const LoadRun run{connections, std::min(settings.client_threads, connections), settings.warmup_s,
                    static_cast<double>(settings.duration_s)};
  RenderMeasurement r;
  r.load = measure_load(
      run, counters, control,
      [&](asio::io_context& io, int c) {
        const auto i = static_cast<std::size_t>(c);
        spawn_connection(io, control,
                         render_connection(
                             io, shared, i * viewers.size() / static_cast<std::size_t>(connections),
                             counters[i], latencies[i], times[i]));
      },
      [&server] { return server.cpu(); });
  add_latencies(r.load, latencies);
  r.queued_us_p50 = median_of(times, &FrameTimes::queued);
  r.cache_us_p50 = median_of(times, &FrameTimes::cache);
  r.render_us_p50 = median_of(times, &FrameTimes::render);
  r.encode_us_p50 = median_of(times, &FrameTimes::encode);
  return r;
}

double jpeg_frame_psnr_db(const ServerUnderTest& server, const Dataset& dataset,
                          const std::string& served_name, int size, int stride) {
  std::vector<Viewer> viewers;
  const auto& points = client::thesis_path().points;
  for (std::size_t k = 0; k < points.size(); k += static_cast<std::size_t>(stride))
    viewers.push_back(client::viewer_at(dataset.geometry(), points[k], size, size));
  asio::io_context io;
  std::exception_ptr failure;
  double sum_db = 0;
  asio::co_spawn(
      io,
      [&]() -> asio::awaitable<void> {
        auto c = std::make_shared<client::Connection>(io);
        co_await c->open("127.0.0.1", server.port(), "lfbench-psnr", "", std::chrono::seconds(10));
        JpegCodec codec;
        // A frame's bytes (copied: the reply's buffer goes with it).
        const auto fetch =
            [&](const Viewer& v,
                proto::ImageEncoding encoding) -> asio::awaitable<std::vector<std::uint8_t>> {
          const std::uint32_t id = c->send(convert::render_request(
              served_name, v, client::ModelOptions{}.scheme,
              {.encoding = encoding, .jpeg_quality = 90, .subsampling = proto::Subsampling::k420}));
          const client::Reply r = co_await c->receive(id, std::chrono::seconds(60));
          c->forget(id);
          const auto* frame = std::get_if<proto::Frame>(&r.message);
          if (frame == nullptr) throw Error("lfserver did not answer RENDER with FRAME");
          co_return std::vector<std::uint8_t>(frame->data.begin(), frame->data.end());
        };
        for (const Viewer& v : viewers) {
          Image reference(v.width, v.height), decoded;
          reference.pixels = co_await fetch(v, proto::ImageEncoding::kRaw);
          if (reference.pixels.size() != 3 * static_cast<std::size_t>(v.width) * v.height)
            throw Error("lfserver's raw frame has the wrong size");
          codec.decode(co_await fetch(v, proto::ImageEncoding::kJpeg), decoded);
          sum_db += compare_images(reference, decoded).psnr_db;
        }
        c->close();
      },
      [&](std::exception_ptr e) { failure = e; });
  io.run();
  if (failure) std::rethrow_exception(failure);
  return sum_db / static_cast<double>(viewers.size());
}

}  // namespace lf::bench
