// lfmodel calibrate: the model's parameters measured against a running lfserver.
#include <spdlog/spdlog.h>

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/io_context.hpp>
#include <iostream>

#include "cli/cli.h"
#include "client/models.h"
#include "client/path.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/parse.h"
#include "lfmodel/lfmodel.h"

namespace po = boost::program_options;
namespace asio = boost::asio;

namespace lf::lfmodel {

using model::Parameters;
namespace proto = protocol;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// What the measuring steps share: the connection, the run's settings, the dataset's geometry and
// the parameters measured so far (later steps take earlier ones out of their figures).
struct Calibration {
  Calibration(client::Connection& c, client::ModelOptions o, int n)
      : connection(c), options(std::move(o)), repeats(n) {}
  client::Connection& connection;
  client::ModelOptions options;  // the dataset, the timeout; the default scheme
  int repeats;                   // measurements per figure
  Parameters p;
  nlohmann::json notes;
  SlabGeometry geometry;
  // The thesis's path, and the square frame size of the render measurements.
  client::Path path = client::thesis_path();
  int frame_size = 0;
  // The i-th viewpoint along the path, cycling, at the frame size.
  Viewer viewer(int i) const {
    const auto& point = path.points[static_cast<std::size_t>(i) % path.points.size()];
    return client::viewer_at(geometry, point, frame_size, frame_size);
  }
  double frame_pixels() const { return static_cast<double>(frame_size) * frame_size; }
};

// The server's first dataset, when none was named.
asio::awaitable<std::string> first_dataset(client::Connection& c,
                                           std::chrono::milliseconds timeout) {
  const auto id = c.send(proto::ListDatasets{});
  client::Reply r = co_await c.receive(id, timeout);
  c.forget(id);
  const auto* list = std::get_if<proto::DatasetList>(&r.message);
  if (list == nullptr || list->datasets.empty()) throw Error("the server serves no dataset");
  co_return list->datasets.front().name;
}

// Latency: round trips of the smallest request.
asio::awaitable<void> measure_latency(Calibration& k) {
  std::vector<double> rtt;
  for (int i = 0; i < 10 * k.repeats; ++i) {
    const auto t0 = Clock::now();
    const auto id = k.connection.send(proto::Ping{static_cast<std::uint64_t>(i)});
    co_await k.connection.receive(id, k.options.timeout);
    k.connection.forget(id);
    rtt.push_back(seconds_since(t0));
  }
  k.p.link.latency_s = median(rtt) / 2;
  spdlog::info("latency: median round trip {:.1f} us, L = {:.1f} us", 1e6 * median(rtt),
               1e6 * k.p.link.latency_s);
}

// Bandwidth: a whole-dataset stream as stored, only counted (no decoding in the way).
asio::awaitable<void> measure_bandwidth(Calibration& k) {
  const auto t0 = Clock::now();
  const auto id =
      k.connection.send(proto::GetDataset{k.options.dataset, proto::WantedEncoding::kStored});
  std::uint64_t bytes = 0;
  while (true) {
    client::Reply r = co_await k.connection.receive(id, k.options.timeout);
    bytes += r.wire_bytes();
    if (std::holds_alternative<proto::DatasetEnd>(r.message)) break;
    if (std::holds_alternative<proto::ErrorReply>(r.message)) {
      throw Error("the server refused the dataset stream");
    }
  }
  k.connection.forget(id);
  const double seconds = seconds_since(t0);
  k.p.link.bandwidth_bps =
      8.0 * static_cast<double>(bytes) / std::max(1e-9, seconds - 2 * k.p.link.latency_s);
  spdlog::info("bandwidth: {:.1f} MB streamed in {:.1f} ms: B = {:.3g} bit/s",
               static_cast<double>(bytes) / 1e6, 1e3 * seconds, k.p.link.bandwidth_bps);
}

// Decode cost: the local model's whole-dataset download decodes every stored tile. Also the
// dataset's geometry and stored bits per pixel.
asio::awaitable<void> measure_decode(Calibration& k) {
  auto local = co_await client::make_model(client::Mode::kLocal, k.connection, k.options);
  const client::RemoteDataset& d = local->dataset();
  const SlabGeometry& g = d.geometry;
  k.geometry = g;
  k.frame_size = std::min(512, std::max(g.image_width, g.image_height) * 2);
  k.p.cameras = g.camera_count();
  k.p.image_width = g.image_width;
  k.p.image_height = g.image_height;
  const double dataset_pixels =
      static_cast<double>(g.camera_count()) * g.image_width * g.image_height;
  const client::FrameCost download = co_await local->setup();
  k.p.client_decode_pixel_s = download.render_ms / 1e3 / dataset_pixels;
  k.p.stored_bits_per_pixel = 8.0 * static_cast<double>(d.metadata.stored_bytes) / dataset_pixels;
  spdlog::info("stored {:.2f} bits per pixel; decoding {:.2f} ns per pixel",
               k.p.stored_bits_per_pixel, 1e9 * k.p.client_decode_pixel_s);
}

// Per-pixel render cost of one scheme, on this client (local model) and on the server (remote,
// raw frames).
asio::awaitable<void> measure_render_cost(Calibration& k, Scheme scheme) {
  const auto s = static_cast<std::size_t>(scheme);
  client::ModelOptions o = k.options;
  o.scheme = scheme;
  auto lm = co_await client::make_model(client::Mode::kLocal, k.connection, o);
  co_await lm->setup();
  auto rm = co_await client::make_model(client::Mode::kRemote, k.connection, o);
  std::vector<double> client_s, server_s;
  Image frame;
  for (int i = 0; i < k.repeats; ++i) {
    const Viewer v = k.viewer(i);
    const client::FrameCost lc = co_await lm->render_frame(v, frame);
    const client::FrameCost rc = co_await rm->render_frame(v, frame);
    if (i >= 2) {  // the first frames warm the caches
      client_s.push_back(lc.render_ms / 1e3);
      server_s.push_back(rc.server_ms / 1e3);
    }
  }
  k.p.client_pixel_s[s] = median(client_s) / k.frame_pixels();
  k.p.server_pixel_s[s] = median(server_s) / k.frame_pixels();
  spdlog::info("{}: C_r client {:.2f} ns, server {:.2f} ns per pixel ({}x{})", to_string(scheme),
               1e9 * k.p.client_pixel_s[s], 1e9 * k.p.server_pixel_s[s], k.frame_size,
               k.frame_size);
}

// JPEG frames: their size and the server's encode cost beyond the render.
asio::awaitable<void> measure_jpeg_frames(Calibration& k) {
  client::ModelOptions jpeg = k.options;
  jpeg.frame.encoding = proto::ImageEncoding::kJpeg;
  auto rj = co_await client::make_model(client::Mode::kRemote, k.connection, jpeg);
  std::vector<double> bits, encode;
  Image frame;
  for (int i = 0; i < k.repeats; ++i) {
    const client::FrameCost jc = co_await rj->render_frame(k.viewer(i), frame);
    if (i < 2) continue;
    bits.push_back(8.0 * static_cast<double>(jc.bytes) / k.frame_pixels());
    encode.push_back(jc.server_ms / 1e3 - k.p.server_pixel_s[1] * k.frame_pixels());
  }
  k.p.frame_bits_per_pixel = median(bits);
  k.p.server_encode_pixel_s = std::max(0.0, median(encode) / k.frame_pixels());
  k.notes["jpeg_quality"] = jpeg.frame.jpeg_quality;
  spdlog::info("JPEG frames (q{}): {:.2f} bits per pixel, encode {:.2f} ns per pixel",
               jpeg.frame.jpeg_quality, k.p.frame_bits_per_pixel, 1e9 * k.p.server_encode_pixel_s);
}

// On-demand: what a frame fetches along the thesis's path with the default cache, and its own
// work per output pixel beyond rendering and decoding (footprints, prefetch predictions, the
// cache), from the second pass's frames, the cache warm.
asio::awaitable<void> measure_ondemand(Calibration& k) {
  auto od = co_await client::make_model(client::Mode::kOnDemand, k.connection, k.options);
  const SlabGeometry& g = k.geometry;
  const double frame_pixels = static_cast<double>(g.image_width) * g.image_height;
  const double render_pixel_s = k.p.client_pixel_s[static_cast<std::size_t>(k.options.scheme)];
  double fetched_pixels = 0, fetches = 0;
  int frames = 0;
  std::vector<double> overhead;
  Image frame;
  for (int pass = 0; pass < 2; ++pass) {
    for (const client::PathPoint& point : k.path.points) {
      const Viewer v = client::viewer_at(g, point, g.image_width, g.image_height);
      const client::FrameCost oc = co_await od->render_frame(v, frame);
      const double pixels_fetched = 8.0 * static_cast<double>(oc.bytes) / k.p.stored_bits_per_pixel;
      fetched_pixels += pixels_fetched;
      fetches += oc.fetched;
      ++frames;
      if (pass == 1) {
        const double decode_s = k.p.client_decode_pixel_s * pixels_fetched;
        overhead.push_back((oc.render_ms / 1e3 - decode_s) / frame_pixels - render_pixel_s);
      }
    }
  }
  k.p.ondemand_pixels_per_frame = fetched_pixels / frames;
  k.p.ondemand_fetches_per_frame = fetches / frames;
  k.p.client_ondemand_pixel_s = std::max(0.0, median(overhead));
  spdlog::info(
      "on-demand along the thesis path: {:.0f} camera pixels, {:.1f} fetches per frame, "
      "{:.2f} ns per output pixel beyond the render",
      k.p.ondemand_pixels_per_frame, k.p.ondemand_fetches_per_frame,
      1e9 * k.p.client_ondemand_pixel_s);
}

// The server's cores: its event loops, from its stats.
asio::awaitable<void> ask_server_cores(Calibration& k) {
  const auto id = k.connection.send(proto::GetStats{});
  client::Reply r = co_await k.connection.receive(id, k.options.timeout);
  k.connection.forget(id);
  if (const auto* st = std::get_if<proto::Stats>(&r.message)) {
    k.p.server_cores = static_cast<int>(st->loops);
  }
}

// Every step in turn, on one connection to the server.
asio::awaitable<void> measure_all(Calibration& k) {
  co_await measure_latency(k);
  co_await measure_bandwidth(k);
  co_await measure_decode(k);
  for (const Scheme scheme : kPlaneSchemes) co_await measure_render_cost(k, scheme);
  co_await measure_jpeg_frames(k);
  co_await measure_ondemand(k);
  co_await ask_server_cores(k);
}

// What the command line asks for.
struct Request {
  std::string server = "127.0.0.1:7420", host, token;
  std::uint16_t port = 7420;
  std::string dataset;  // empty: the server's first
  std::string output = "out/model/calibration.json";
  int repeats = 20;
};

// What the calibration found: the parameters, notes on how, and the dataset it measured.
struct Result {
  Parameters p;
  nlohmann::json notes;
  std::string dataset;
};

// Connects to the server and measures every parameter; a client error fails the calibration.
Result run_calibration(const Request& request) {
  Result result;
  result.dataset = request.dataset;
  asio::io_context io;
  std::exception_ptr failure;
  asio::co_spawn(
      io,
      [&]() -> asio::awaitable<void> {
        const auto timeout = std::chrono::milliseconds(60000);
        auto c = std::make_shared<client::Connection>(io);
        co_await c->open(request.host, request.port, "lfmodel", request.token, timeout);
        if (result.dataset.empty()) result.dataset = co_await first_dataset(*c, timeout);
        client::ModelOptions options;
        options.dataset = result.dataset;
        options.timeout = timeout;
        Calibration k(*c, options, request.repeats);
        co_await measure_all(k);
        result.p = k.p;
        result.notes = k.notes;
        c->close();
      },
      [&](std::exception_ptr e) {
        failure = e;
        io.stop();
      });
  io.run();
  if (failure) {
    try {
      std::rethrow_exception(failure);
    } catch (const client::ClientError& e) {
      throw Error(std::string("calibration failed: ") + e.what());
    }
  }
  return result;
}

// The parameters as JSON, with where and when they were measured.
void write_calibration(const Request& request, const Result& result) {
  const std::filesystem::path parent = std::filesystem::path(request.output).parent_path();
  std::filesystem::create_directories(parent.empty() ? "." : parent);
  const nlohmann::json measured = {
      {"server", request.server}, {"dataset", result.dataset}, {"created", cli::utc_timestamp()}};
  const nlohmann::json out = {
      {"parameters", to_json(result.p)}, {"measured", measured}, {"notes", result.notes}};
  write_file_atomic(request.output, out.dump(1) + "\n");
}

}  // namespace

int calibrate(int argc, const char* const* argv) {
  Request r;
  po::options_description options(
      "lfmodel calibrate [options]\n\n"
      "Measures the model's parameters against a running lfserver: latency (pings), bandwidth (a\n"
      "whole-dataset stream), per-pixel render cost per scheme on this client and on the server,\n"
      "JPEG frame size and encode cost, decode cost, and an on-demand frame's fetches along the\n"
      "thesis's path.\n\noptions");
  auto add = options.add_options();
  add("help,h", "show this help");
  add("server", po::value<std::string>(&r.server)->default_value(r.server),
      "host:port of lfserver");
  add("token", po::value<std::string>(&r.token)->default_value(""), "access token");
  add("dataset", po::value<std::string>(&r.dataset)->default_value(""),
      "dataset (default: the server's first)");
  add("output,o", po::value<std::string>(&r.output)->default_value(r.output),
      "where to write the parameters (JSON)");
  add("repeats", po::value<int>(&r.repeats)->default_value(r.repeats),
      "measurements per figure (medians are kept)");
  cli::add_log_level_option(options);
  po::variables_map vm;
  if (!cli::parse(argc, argv, options, vm)) return 0;
  cli::setup_logging(vm);
  const std::size_t colon = r.server.rfind(':');
  if (colon == std::string::npos) throw cli::UsageError("--server must be host:port");
  r.host = r.server.substr(0, colon);
  r.port = static_cast<std::uint16_t>(parse_int(r.server.substr(colon + 1), 1, 65535));
  if (r.repeats < 3) throw cli::UsageError("--repeats must be at least 3");

  write_calibration(r, run_calibration(r));
  std::cout << r.output << "\n";
  return 0;
}

}  // namespace lf::lfmodel
