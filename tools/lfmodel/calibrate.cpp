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

int calibrate(int argc, const char* const* argv) {
  std::string server = "127.0.0.1:7420", dataset, output = "out/model/calibration.json", token;
  int repeats = 20;
  po::options_description options(
      "lfmodel calibrate [options]\n\n"
      "Measures the model's parameters against a running lfserver: latency (pings), bandwidth (a\n"
      "whole-dataset stream), per-pixel render cost per scheme on this client and on the server,\n"
      "JPEG frame size and encode cost, decode cost, and an on-demand frame's fetches along the\n"
      "thesis's path.\n\noptions");
  options.add_options()("help,h", "show this help")(
      "server", po::value<std::string>(&server)->default_value(server), "host:port of lfserver")(
      "token", po::value<std::string>(&token)->default_value(""), "access token")(
      "dataset", po::value<std::string>(&dataset)->default_value(""), "dataset (default: the server's first)")(
      "output,o", po::value<std::string>(&output)->default_value(output), "where to write the parameters (JSON)")(
      "repeats", po::value<int>(&repeats)->default_value(repeats), "measurements per figure (medians are kept)");
  cli::add_log_level_option(options);
  po::variables_map vm;
  if (!cli::parse(argc, argv, options, vm)) return 0;
  cli::setup_logging(vm);
  const std::size_t colon = server.rfind(':');
  if (colon == std::string::npos) throw cli::UsageError("--server must be host:port");
  const std::string host = server.substr(0, colon);
  const auto port = static_cast<std::uint16_t>(parse_int(server.substr(colon + 1), 1, 65535));
  if (repeats < 3) throw cli::UsageError("--repeats must be at least 3");

  Parameters p;
  nlohmann::json notes;
  asio::io_context io;
  std::exception_ptr failure;
  asio::co_spawn(
      io,
      [&]() -> asio::awaitable<void> {
        using client::Connection;
        const auto timeout = std::chrono::milliseconds(60000);
        auto c = std::make_shared<Connection>(io);
        co_await c->open(host, port, "lfmodel", token, timeout);
        if (dataset.empty()) {
          const auto id = c->send(proto::ListDatasets{});
          client::Reply r = co_await c->receive(id, timeout);
          c->forget(id);
          const auto* list = std::get_if<proto::DatasetList>(&r.message);
          if (list == nullptr || list->datasets.empty()) throw Error("the server serves no dataset");
          dataset = list->datasets.front().name;
        }
        // Latency: round trips of the smallest request.
        std::vector<double> rtt;
        for (int i = 0; i < 10 * repeats; ++i) {
          const auto t0 = std::chrono::steady_clock::now();
          const auto id = c->send(proto::Ping{static_cast<std::uint64_t>(i)});
          co_await c->receive(id, timeout);
          c->forget(id);
          rtt.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        p.link.latency_s = median(rtt) / 2;
        spdlog::info("latency: median round trip {:.1f} us, L = {:.1f} us", 1e6 * median(rtt), 1e6 * p.link.latency_s);

        client::ModelOptions model_options;
        model_options.dataset = dataset;
        model_options.timeout = timeout;
        // Bandwidth: a whole-dataset stream as stored, only counted (no decoding in the way).
        {
          const auto t0 = std::chrono::steady_clock::now();
          const auto id = c->send(proto::GetDataset{dataset, proto::WantedEncoding::kStored});
          std::uint64_t bytes = 0;
          while (true) {
            client::Reply r = co_await c->receive(id, timeout);
            bytes += r.wire_bytes();
            if (std::holds_alternative<proto::DatasetEnd>(r.message)) break;
            if (std::holds_alternative<proto::ErrorReply>(r.message)) throw Error("the server refused the dataset stream");
          }
          c->forget(id);
          const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          p.link.bandwidth_bps = 8.0 * static_cast<double>(bytes) / std::max(1e-9, seconds - 2 * p.link.latency_s);
          spdlog::info("bandwidth: {:.1f} MB streamed in {:.1f} ms: B = {:.3g} bit/s", static_cast<double>(bytes) / 1e6, 1e3 * seconds,
                       p.link.bandwidth_bps);
        }
        // Decode cost: the local model's whole-dataset download decodes every stored tile.
        auto local = co_await client::make_model(client::Mode::kLocal, *c, model_options);
        const client::RemoteDataset& d = local->dataset();
        const SlabGeometry& g = d.geometry;
        p.cameras = g.camera_count();
        p.image_width = g.image_width;
        p.image_height = g.image_height;
        const double dataset_pixels = static_cast<double>(g.camera_count()) * g.image_width * g.image_height;
        const client::FrameCost download = co_await local->setup();
        p.client_decode_pixel_s = download.render_ms / 1e3 / dataset_pixels;
        p.stored_bits_per_pixel = 8.0 * static_cast<double>(d.metadata.stored_bytes) / dataset_pixels;
        spdlog::info("stored {:.2f} bits per pixel; decoding {:.2f} ns per pixel", p.stored_bits_per_pixel, 1e9 * p.client_decode_pixel_s);

        // Per-pixel costs per scheme, client (local model) and server (remote, raw frames).
        const client::Path path = client::thesis_path();
        const int size = std::min(512, std::max(g.image_width, g.image_height) * 2);
        const double pixels = static_cast<double>(size) * size;
        Image frame;
        for (const Scheme scheme : kAllSchemes) {
          const auto s = static_cast<std::size_t>(scheme);
          client::ModelOptions o = model_options;
          o.scheme = scheme;
          auto lm = co_await client::make_model(client::Mode::kLocal, *c, o);
          co_await lm->setup();
          auto rm = co_await client::make_model(client::Mode::kRemote, *c, o);
          std::vector<double> client_s, server_s;
          for (int i = 0; i < repeats; ++i) {
            const Viewer v = client::viewer_at(g, path.points[static_cast<std::size_t>(i) % path.points.size()], size, size);
            const client::FrameCost lc = co_await lm->render_frame(v, frame);
            const client::FrameCost rc = co_await rm->render_frame(v, frame);
            if (i >= 2) {  // the first frames warm the caches
              client_s.push_back(lc.render_ms / 1e3);
              server_s.push_back(rc.server_ms / 1e3);
            }
          }
          p.client_pixel_s[s] = median(client_s) / pixels;
          p.server_pixel_s[s] = median(server_s) / pixels;
          spdlog::info("{}: C_r client {:.2f} ns, server {:.2f} ns per pixel ({}x{})", to_string(scheme), 1e9 * p.client_pixel_s[s],
                       1e9 * p.server_pixel_s[s], size, size);
        }
        // JPEG frames: size and encode cost.
        client::ModelOptions jpeg = model_options;
        jpeg.frame.encoding = proto::ImageEncoding::kJpeg;
        auto rj = co_await client::make_model(client::Mode::kRemote, *c, jpeg);
        std::vector<double> bits, encode;
        for (int i = 0; i < repeats; ++i) {
          const Viewer v = client::viewer_at(g, path.points[static_cast<std::size_t>(i) % path.points.size()], size, size);
          const client::FrameCost jc = co_await rj->render_frame(v, frame);
          if (i < 2) continue;
          bits.push_back(8.0 * static_cast<double>(jc.bytes) / pixels);
          encode.push_back(jc.server_ms / 1e3 - p.server_pixel_s[1] * pixels);
        }
        p.frame_bits_per_pixel = median(bits);
        p.server_encode_pixel_s = std::max(0.0, median(encode) / pixels);
        notes["jpeg_quality"] = jpeg.frame.jpeg_quality;
        spdlog::info("JPEG frames (q{}): {:.2f} bits per pixel, encode {:.2f} ns per pixel", jpeg.frame.jpeg_quality,
                     p.frame_bits_per_pixel, 1e9 * p.server_encode_pixel_s);
        // On-demand: what a frame fetches along the thesis's path with the default cache.
        auto od = co_await client::make_model(client::Mode::kOnDemand, *c, model_options);
        // Its own work per output pixel beyond rendering and decoding (footprints, prefetch
        // predictions, the cache): the second pass's frames, the cache warm.
        double fetched_pixels = 0, fetches = 0;
        int frames = 0;
        std::vector<double> overhead;
        const double frame_pixels = static_cast<double>(g.image_width) * g.image_height;
        for (int pass = 0; pass < 2; ++pass) {
          for (const client::PathPoint& point : path.points) {
            const client::FrameCost oc = co_await od->render_frame(client::viewer_at(g, point, g.image_width, g.image_height), frame);
            const double pixels_fetched = 8.0 * static_cast<double>(oc.bytes) / p.stored_bits_per_pixel;
            fetched_pixels += pixels_fetched;
            fetches += oc.fetched;
            ++frames;
            if (pass == 1) {
              overhead.push_back((oc.render_ms / 1e3 - p.client_decode_pixel_s * pixels_fetched) / frame_pixels -
                                 p.client_pixel_s[static_cast<std::size_t>(model_options.scheme)]);
            }
          }
        }
        p.ondemand_pixels_per_frame = fetched_pixels / frames;
        p.ondemand_fetches_per_frame = fetches / frames;
        p.client_ondemand_pixel_s = std::max(0.0, median(overhead));
        spdlog::info("on-demand along the thesis path: {:.0f} camera pixels, {:.1f} fetches per frame, {:.2f} ns per output pixel "
                     "beyond the render",
                     p.ondemand_pixels_per_frame, p.ondemand_fetches_per_frame, 1e9 * p.client_ondemand_pixel_s);
        // The server's cores.
        const auto id = c->send(proto::GetStats{});
        client::Reply r = co_await c->receive(id, timeout);
        c->forget(id);
        if (const auto* st = std::get_if<proto::Stats>(&r.message)) p.server_cores = static_cast<int>(st->loops);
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
  std::filesystem::create_directories(std::filesystem::path(output).parent_path().empty() ? "." : std::filesystem::path(output).parent_path());
  nlohmann::json out = {{"parameters", to_json(p)},
                        {"measured", {{"server", server}, {"dataset", dataset}, {"created", cli::utc_timestamp()}}},
                        {"notes", notes}};
  write_file_atomic(output, out.dump(1) + "\n");
  std::cout << output << "\n";
  return 0;
}

}  // namespace lf::lfmodel
