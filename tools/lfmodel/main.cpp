// lfmodel: the cost model (src/model/cost_model.h) as a tool.
//   calibrate  measures the parameters on this machine and link, against a running lfserver
//   predict    prints what-if tables like the thesis's Tables 5.10-5.13
//   compare    puts a load-generator run (frames.csv) beside the model's prediction
#include <spdlog/spdlog.h>

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/io_context.hpp>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli/cli.h"
#include "client/models.h"
#include "client/path.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/parse.h"
#include "model/cost_model.h"

namespace po = boost::program_options;
namespace asio = boost::asio;

namespace lf::lfmodel {
namespace {

using model::Parameters;
namespace proto = protocol;

// ---- Parameters on disk --------------------------------------------------------------------------

nlohmann::json to_json(const Parameters& p) {
  return {{"latency_s", p.link.latency_s},
          {"bandwidth_bps", p.link.bandwidth_bps},
          {"client_pixel_s", p.client_pixel_s},
          {"server_pixel_s", p.server_pixel_s},
          {"server_encode_pixel_s", p.server_encode_pixel_s},
          {"frame_bits_per_pixel", p.frame_bits_per_pixel},
          {"stored_bits_per_pixel", p.stored_bits_per_pixel},
          {"client_decode_pixel_s", p.client_decode_pixel_s},
          {"server_cores", p.server_cores},
          {"cameras", p.cameras},
          {"image_width", p.image_width},
          {"image_height", p.image_height},
          {"ondemand_pixels_per_frame", p.ondemand_pixels_per_frame},
          {"ondemand_fetches_per_frame", p.ondemand_fetches_per_frame}};
}

Parameters parameters_from_json(const nlohmann::json& j, const std::string& where) {
  try {
    Parameters p;
    p.link.latency_s = j.at("latency_s").get<double>();
    p.link.bandwidth_bps = j.at("bandwidth_bps").get<double>();
    p.client_pixel_s = j.at("client_pixel_s").get<std::array<double, 4>>();
    p.server_pixel_s = j.at("server_pixel_s").get<std::array<double, 4>>();
    p.server_encode_pixel_s = j.at("server_encode_pixel_s").get<double>();
    p.frame_bits_per_pixel = j.at("frame_bits_per_pixel").get<double>();
    p.stored_bits_per_pixel = j.at("stored_bits_per_pixel").get<double>();
    p.client_decode_pixel_s = j.at("client_decode_pixel_s").get<double>();
    p.server_cores = j.at("server_cores").get<int>();
    p.cameras = j.at("cameras").get<int>();
    p.image_width = j.at("image_width").get<int>();
    p.image_height = j.at("image_height").get<int>();
    p.ondemand_pixels_per_frame = j.at("ondemand_pixels_per_frame").get<double>();
    p.ondemand_fetches_per_frame = j.at("ondemand_fetches_per_frame").get<double>();
    if (!(p.link.bandwidth_bps > 0) || p.link.latency_s < 0 || p.server_cores < 1) throw Error("values out of range");
    return p;
  } catch (const nlohmann::json::exception& e) {
    throw Error(where + ": " + e.what());
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
}

Parameters read_parameters(const std::string& file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_text_file(file));
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(file + ": not valid JSON (" + e.what() + ")");
  }
  return parameters_from_json(j.contains("parameters") ? j.at("parameters") : j, file);
}

// The thesis's own testbed (its Table 5.2 and eq. 5.12): L = 0.675 ms, B = 97.5 Mb/s in binary
// megabits, 8 bits per pixel, C_r = 1.135790e-4 ms per pixel, a dual-processor server, 16x16
// cameras, four 512x512 images per on-demand frame.
Parameters thesis_parameters() {
  Parameters p;
  p.link = {0.675e-3, 97.5 * 1024 * 1024};
  p.client_pixel_s.fill(1.135790e-7);
  p.server_pixel_s.fill(1.135790e-7);
  p.frame_bits_per_pixel = 8;
  p.stored_bits_per_pixel = 8;
  p.server_cores = 2;
  p.cameras = 256;
  p.image_width = p.image_height = 512;
  p.ondemand_pixels_per_frame = 4.0 * 512 * 512;
  p.ondemand_fetches_per_frame = 4;
  return p;
}

// ---- calibrate ---------------------------------------------------------------------------------

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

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
      "repeats", po::value<int>(&repeats)->default_value(repeats), "measurements per figure (medians are kept)")(
      "log-level", po::value<std::string>()->default_value("info"), "log level");
  po::variables_map vm;
  if (!cli::parse(argc, argv, options, vm)) return 0;
  cli::setup_logging(vm["log-level"].as<std::string>());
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
        jpeg.frame_encoding = proto::ImageEncoding::kJpeg;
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
        notes["jpeg_quality"] = jpeg.jpeg_quality;
        spdlog::info("JPEG frames (q{}): {:.2f} bits per pixel, encode {:.2f} ns per pixel", jpeg.jpeg_quality,
                     p.frame_bits_per_pixel, 1e9 * p.server_encode_pixel_s);
        // On-demand: what a frame fetches along the thesis's path with the default cache.
        auto od = co_await client::make_model(client::Mode::kOnDemand, *c, model_options);
        double fetched_pixels = 0, fetches = 0;
        int frames = 0;
        for (int pass = 0; pass < 2; ++pass) {
          for (const client::PathPoint& point : path.points) {
            const client::FrameCost oc = co_await od->render_frame(client::viewer_at(g, point, g.image_width, g.image_height), frame);
            fetched_pixels += 8.0 * static_cast<double>(oc.bytes) / p.stored_bits_per_pixel;
            fetches += oc.fetched;
            ++frames;
          }
        }
        p.ondemand_pixels_per_frame = fetched_pixels / frames;
        p.ondemand_fetches_per_frame = fetches / frames;
        spdlog::info("on-demand along the thesis path: {:.0f} camera pixels, {:.1f} fetches per frame", p.ondemand_pixels_per_frame,
                     p.ondemand_fetches_per_frame);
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

// ---- predict -----------------------------------------------------------------------------------

std::vector<double> parse_list(const std::string& text, bool bandwidth) {
  std::vector<double> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    double scale = 1;
    if (bandwidth && !item.empty()) {
      const char unit = item.back();
      if (unit == 'k' || unit == 'K') scale = 1e3;
      if (unit == 'M') scale = 1e6;
      if (unit == 'G') scale = 1e9;
      if (scale != 1) item.pop_back();
    }
    out.push_back(parse_double(item) * scale);
  }
  if (out.empty()) throw cli::UsageError("empty list '" + text + "'");
  return out;
}

std::string fmt_ms(double s) { return std::isinf(s) ? "inf" : fmt::format("{:.2f}", 1e3 * s); }

int predict(int argc, const char* const* argv) {
  std::string calibration, sizes_text = "128,256,512,640,768,1024,1152,1536,2048", clients_text = "1,2,4,8,16,32",
                           bandwidths_text = "10M,100M,1G,10G", scheme_text = "uv-bilinear";
  po::options_description options(
      "lfmodel predict [options]\n\n"
      "What-if tables from the cost model (like the thesis's Tables 5.10-5.13): each model's\n"
      "transfer, render and total time and frame rate per resolution and bandwidth, and the\n"
      "remote model's queue as clients join.\n\noptions");
  options.add_options()("help,h", "show this help")(
      "calibration", po::value<std::string>(&calibration)->default_value(""), "parameters from lfmodel calibrate")(
      "thesis", "use the thesis's own parameters (its Table 5.2)")(
      "sizes", po::value<std::string>(&sizes_text)->default_value(sizes_text), "square frame sizes")(
      "clients", po::value<std::string>(&clients_text)->default_value(clients_text), "client counts")(
      "bandwidths", po::value<std::string>(&bandwidths_text)->default_value(bandwidths_text), "link rates, bit/s (k, M, G suffixes)")(
      "scheme", po::value<std::string>(&scheme_text)->default_value(scheme_text), "interpolation scheme");
  po::variables_map vm;
  if (!cli::parse(argc, argv, options, vm)) return 0;
  Parameters base;
  if (vm.count("thesis")) {
    base = thesis_parameters();
  } else if (!calibration.empty()) {
    base = read_parameters(calibration);
  } else {
    throw cli::UsageError("give --calibration FILE (from lfmodel calibrate) or --thesis");
  }
  const int scheme = static_cast<int>(parse_scheme(scheme_text));
  const auto sizes = parse_list(sizes_text, false);
  const auto clients = parse_list(clients_text, false);
  const auto bandwidths = parse_list(bandwidths_text, true);

  std::cout << "Parameters: L = " << fmt::format("{:.3f}", 1e3 * base.link.latency_s) << " ms, C_r(client) = "
            << fmt::format("{:.3g}", base.client_pixel_s[static_cast<std::size_t>(scheme)]) << " s/px, C_r(server) = "
            << fmt::format("{:.3g}", base.server_pixel_s[static_cast<std::size_t>(scheme)]) << " s/px, frame "
            << fmt::format("{:.2f}", base.frame_bits_per_pixel) << " bit/px, stored "
            << fmt::format("{:.2f}", base.stored_bits_per_pixel) << " bit/px, " << base.server_cores << " server cores\n";
  for (const model::Model m : {model::Model::kRemote, model::Model::kLocal, model::Model::kOnDemand}) {
    std::cout << "\n" << to_string(m) << ", one client: "
              << (m == model::Model::kLocal ? "download ms (once) / frame ms / fps" : "transfer ms + render ms = total ms / fps")
              << "\n";
    std::cout << fmt::format("{:>10}", "size");
    for (const double b : bandwidths) std::cout << fmt::format(" | {:>34}", fmt::format("{:g} Mb/s", b / 1e6));
    std::cout << "\n";
    for (const double size : sizes) {
      std::cout << fmt::format("{:>10}", fmt::format("{}x{}", size, size));
      for (const double b : bandwidths) {
        Parameters p = base;
        p.link.bandwidth_bps = b;
        if (m == model::Model::kLocal) {
          // The thesis's local model downloads a dataset of the frame's own resolution.
          p.image_width = p.image_height = static_cast<int>(size);
        }
        const model::Prediction r = model::predict(p, {m, static_cast<int>(size), static_cast<int>(size), scheme, 1, 0});
        const std::string cell = m == model::Model::kLocal
                                     ? fmt::format("{} / {} / {:.1f}", fmt_ms(r.setup_s), fmt_ms(r.total_s), r.fps())
                                     : fmt::format("{} + {} = {} / {:.1f}", fmt_ms(r.transfer_s), fmt_ms(r.render_s), fmt_ms(r.total_s), r.fps());
        std::cout << fmt::format(" | {:>34}", cell);
      }
      std::cout << "\n";
    }
  }
  std::cout << "\nremote, closed loop, at " << fmt::format("{:g}", base.link.bandwidth_bps / 1e6)
            << " Mb/s: queue ms / total ms / fps per client (rho; * saturated)\n";
  std::cout << fmt::format("{:>10}", "clients");
  for (const double size : sizes) std::cout << fmt::format(" | {:>30}", fmt::format("{}x{}", size, size));
  std::cout << "\n";
  for (const double n : clients) {
    std::cout << fmt::format("{:>10}", n);
    for (const double size : sizes) {
      const model::Prediction r = model::predict(base, {model::Model::kRemote, static_cast<int>(size), static_cast<int>(size), scheme,
                                                        static_cast<int>(n), 0});
      std::cout << fmt::format(" | {:>30}", fmt::format("{} / {} / {:.1f} ({:.2f}{})", fmt_ms(r.queue_s), fmt_ms(r.total_s), r.fps(),
                                                         r.rho, r.saturated ? "*" : ""));
    }
    std::cout << "\n";
  }
  return 0;
}

// ---- compare -----------------------------------------------------------------------------------

struct Group {
  std::string mode;
  int clients = 0, width = 0, height = 0;
  int scheme = 1;
  int frames = 0;
  double transfer = 0, render = 0, queue = 0, server = 0, total = 0, bytes = 0;
  double setup = 0, setup_bytes = 0;
  int setups = 0;
  std::map<int, std::pair<double, double>> spans;  // client -> first start, last end (ms)
  std::map<int, int> frames_of;
};

int compare(int argc, const char* const* argv) {
  std::string calibration, run;
  po::options_description options(
      "lfmodel compare RUN.csv --calibration FILE\n\n"
      "Model against measurement for a load-generator run: per model, client count and frame\n"
      "size, measured and modelled transfer, render, queue and total time with the relative\n"
      "error |(Y - X) / Y| (Y the model, X the measurement), and the server's utilisation.\n\noptions");
  options.add_options()("help,h", "show this help")("run", po::value<std::string>(&run), "frames.csv of lfloadgen")(
      "calibration", po::value<std::string>(&calibration)->default_value("out/model/calibration.json"), "parameters");
  po::positional_options_description positional;
  positional.add("run", 1);
  po::variables_map vm;
  if (!cli::parse(argc, argv, options, vm, &positional)) return 0;
  if (run.empty()) throw cli::UsageError("give the run's frames.csv");
  const Parameters base = read_parameters(calibration);

  std::istringstream in(read_text_file(run));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::stringstream h(line);
    for (std::string f; std::getline(h, f, ',');) header.push_back(f);
  }
  const auto column = [&](const char* name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw Error(run + ": no column '" + name + "' (not a frames.csv of lfloadgen?)");
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t c_clients = column("clients"), c_width = column("width"), c_height = column("height"), c_scheme = column("scheme"),
                    c_client = column("client"), c_frame = column("frame"), c_mode = column("mode"), c_start = column("start_ms"),
                    c_render = column("render_ms"), c_transfer = column("transfer_ms"), c_queue = column("queue_ms"),
                    c_server = column("server_ms"), c_total = column("total_ms"), c_bytes = column("bytes"), c_status = column("status");
  std::map<std::tuple<std::string, int, int, int>, Group> groups;
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    std::vector<std::string> f;
    std::stringstream fields(line);
    for (std::string v; std::getline(fields, v, ',');) f.push_back(v);
    if (f.size() < header.size() - 1) throw Error(run + ":" + std::to_string(number) + ": too few fields");
    if (f[c_status] != "ok") continue;
    const auto d = [&](std::size_t i) { return parse_double(f[i]); };
    const int clients = std::stoi(f[c_clients]), width = std::stoi(f[c_width]), height = std::stoi(f[c_height]);
    Group& g = groups[{f[c_mode], clients, width, height}];
    g.mode = f[c_mode];
    g.clients = clients;
    g.width = width;
    g.height = height;
    g.scheme = static_cast<int>(parse_scheme(f[c_scheme]));
    const int frame = std::stoi(f[c_frame]);
    if (frame < 0) {
      g.setup += d(c_total);
      g.setup_bytes += d(c_bytes);
      ++g.setups;
      continue;
    }
    ++g.frames;
    g.transfer += d(c_transfer);
    g.render += d(c_render);
    g.queue += d(c_queue);
    g.server += d(c_server);
    g.total += d(c_total);
    g.bytes += d(c_bytes);
    const int client = std::stoi(f[c_client]);
    const double start = d(c_start), end = start + d(c_total);
    auto [it, fresh] = g.spans.try_emplace(client, start, end);
    if (!fresh) {
      it->second.first = std::min(it->second.first, start);
      it->second.second = std::max(it->second.second, end);
    }
    ++g.frames_of[client];
  }
  if (groups.empty()) throw Error(run + ": no successful frames");

  const auto err = [](double model, double measured) {
    const double e = model::relative_error(model, measured);
    return std::isinf(e) ? std::string("-") : fmt::format("{:.0f}%", 100 * e);
  };
  std::cout << fmt::format("{:<9} {:>7} {:>9} | {:>17} {:>5} | {:>17} {:>5} | {:>17} {:>5} | {:>17} {:>5} | {:>6}\n", "model", "clients",
                           "size", "transfer ms Y / X", "err", "render ms Y / X", "err", "queue ms Y / X", "err", "total ms Y / X",
                           "err", "rho");
  for (auto& [key, g] : groups) {
    if (g.frames == 0) continue;
    const double n = g.frames;
    // The measured arrival rate per client: frames over its span.
    double rate = 0;
    for (const auto& [client, span] : g.spans) {
      const double seconds = (span.second - span.first) / 1e3;
      if (seconds > 0) rate += g.frames_of[client] / seconds;
    }
    rate /= static_cast<double>(std::max<std::size_t>(1, g.spans.size()));
    Parameters p = base;
    model::Scenario s{model::Model::kRemote, g.width, g.height, g.scheme, g.clients, rate};
    double measured_render = g.render / n;
    if (g.mode == "local") s.model = model::Model::kLocal;
    if (g.mode == "ondemand") {
      s.model = model::Model::kOnDemand;
      // The bytes this run's frames actually fetched (they depend on path and cache).
      p.ondemand_pixels_per_frame = 8.0 * (g.bytes / n) / p.stored_bits_per_pixel;
      p.ondemand_fetches_per_frame = g.bytes > 0 ? 1 : 0;
    }
    if (g.mode == "remote") measured_render = g.server / n;  // the server renders
    const model::Prediction y = model::predict(p, s);
    std::cout << fmt::format("{:<9} {:>7} {:>9} | {:>17} {:>5} | {:>17} {:>5} | {:>17} {:>5} | {:>17} {:>5} | {:>5.2f}{}\n", g.mode,
                             g.clients, fmt::format("{}x{}", g.width, g.height),
                             fmt::format("{} / {:.2f}", fmt_ms(y.transfer_s), g.transfer / n), err(y.transfer_s * 1e3, g.transfer / n),
                             fmt::format("{} / {:.2f}", fmt_ms(y.render_s), measured_render), err(y.render_s * 1e3, measured_render),
                             fmt::format("{} / {:.2f}", fmt_ms(y.queue_s), g.queue / n), err(y.queue_s * 1e3, g.queue / n),
                             fmt::format("{} / {:.2f}", fmt_ms(y.total_s), g.total / n), err(y.total_s * 1e3, g.total / n), y.rho,
                             y.saturated ? " saturated" : (y.rho > 0.8 ? " near saturation" : ""));
    if (g.setups > 0) {
      std::cout << fmt::format("{:<9} {:>7} {:>9}   download: model {} ms, measured {:.1f} ms ({})\n", g.mode, g.clients, "",
                               fmt_ms(y.setup_s), g.setup / g.setups, err(y.setup_s * 1e3, g.setup / g.setups));
    }
  }
  std::cout << "(Y: model, X: measured means; err: |(Y - X) / Y|; remote render is the server's; rho: server utilisation per core at "
               "the measured frame rate)\n";
  return 0;
}

}  // namespace
}  // namespace lf::lfmodel

int main(int argc, char** argv) {
  static constexpr const char* kUsage =
      "usage: lfmodel <command> [options]\n\n"
      "The cost model of the three transmission models (docs/results.md).\n\n"
      "commands:\n"
      "  calibrate   measure the parameters against a running lfserver\n"
      "  predict     what-if tables per model, resolution, bandwidth and client count\n"
      "  compare     model against a load-generator run (frames.csv)\n\n"
      "Run 'lfmodel <command> --help' for a command's options.\n";
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    std::cout << kUsage;
    return argc < 2 ? lf::cli::kExitUsage : 0;
  }
  const std::string command = argv[1];
  if (command == "calibrate") return lf::cli::run("lfmodel calibrate", [&] { return lf::lfmodel::calibrate(argc - 1, argv + 1); });
  if (command == "predict") return lf::cli::run("lfmodel predict", [&] { return lf::lfmodel::predict(argc - 1, argv + 1); });
  if (command == "compare") return lf::cli::run("lfmodel compare", [&] { return lf::lfmodel::compare(argc - 1, argv + 1); });
  std::cerr << "lfmodel: unknown command '" << command << "' (see lfmodel --help)\n";
  return lf::cli::kExitUsage;
}
