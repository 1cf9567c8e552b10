// lfloadgen: N concurrent simulated clients replaying navigation paths against lfserver under
// the local, remote and on-demand models, writing every frame's costs to CSV; and
// `lfloadgen path`, which writes navigation paths.
#include <spdlog/spdlog.h>

#include <cstring>
#include <filesystem>
#include <iostream>

#include "auth/access_token.h"
#include "cli/cli.h"
#include "client/path.h"
#include "common/error.h"
#include "common/parse.h"
#include "report.h"
#include "room_run.h"
#include "run.h"

namespace po = boost::program_options;

namespace lf::loadgen {
namespace {

// Some client failed for good; the run's files hold what was measured (--help).
constexpr int kExitClientsFailed = 3;

int run_command(int argc, const char* const* argv) {
  RunConfig cfg;
  po::options_description options(
      "lfloadgen [run] [options]\n\n"
      "Simulated clients replay a navigation path against lfserver and record every frame's\n"
      "render, transfer and queue time (docs/client.md).\n\n"
      "Exit status: 0 every client of every mode ran to its end; 1 an error before any mode\n"
      "could run (the server unreachable, bad files); 2 bad usage; 3 some client failed for\n"
      "good (its connection lost and not re-established within --reconnect-attempts, its\n"
      "download or set-up failed, or its mode could not reach\n"
      "the server): frames.csv and summary.csv still hold everything measured, and why.\n\n"
      "options");
  auto add = options.add_options();
  add("help,h", "show this help");
  add("server", po::value<std::string>()->default_value("127.0.0.1:7420"),
      "host:port of lfserver, or a list host:port,host:port,... to fail over along");
  add("reconnect-attempts",
      po::value<int>(&cfg.reconnect.max_attempts)->default_value(cfg.reconnect.max_attempts),
      "attempts to re-establish a lost connection (each with the next server); 0: a lost "
      "connection ends its client");
  add("reconnect-delay", po::value<int>()->default_value(100),
      "ms before the first reconnect attempt; doubled per attempt, with jitter");
  add("reconnect-max-delay", po::value<int>()->default_value(2000),
      "ms between reconnect attempts at most");
  add("token", po::value<std::string>(&cfg.token)->default_value(""),
      "access token, if the server wants one (its --access-token, or a signed token)");
  add("token-file", po::value<std::string>(),
      "read the access token from this file (a signed token from lfserver token; surrounding "
      "whitespace is ignored)");
  add("tls-ca", po::value<std::string>(),
      "speak TLS to the server (its --tls-cert), verifying its certificate against the CAs of "
      "this file (PEM)");
  add("tls-cert", po::value<std::string>(),
      "with --tls-ca: present this client certificate (PEM), for a server that asks for one "
      "(its --tls-client-ca); needs --tls-key");
  add("tls-key", po::value<std::string>(), "the client certificate's private key (PEM)");
  add("http-tiles", po::value<std::string>(),
      "HOST:PORT[,HOST:PORT...]: on-demand and local clients fetch stored tiles over HTTP from\n"
      "these (lfserver's --http-port, or a cache in front of it such as\n"
      "configs/nginx-tile-cache.conf), failing over in order; metadata still comes over the\n"
      "protocol from --server (default: tiles over the protocol too)");
  add("http-pipeline", po::value<int>(&cfg.http_pipeline)->default_value(cfg.http_pipeline),
      "with --http-tiles: HTTP requests in flight per client (pipelined on its connection)");
  add("dataset", po::value<std::string>(&cfg.model.dataset)->default_value(""),
      "dataset name (default: the server's first)");
  add("mode", po::value<std::string>()->default_value("all"),
      "local, remote, ondemand, or all (one after another); or room: the clients share views in\n"
      "rooms (--controllers, --room-size, --room-views)");
  RoomConfig rooms;
  add("controllers", po::value<int>(&rooms.controllers)->default_value(rooms.controllers),
      "--mode room: members per room that replay the path (the first of each room creates it);\n"
      "more than one: the multiple-controllers policy");
  add("room-size", po::value<int>(&rooms.room_size)->default_value(0),
      "--mode room: members per room; 0: every client in one room");
  add("room-views", po::bool_switch(&rooms.views_only),
      "--mode room: members want the views alone (they would render themselves), not frames");
  add("clients,n", po::value<int>(&cfg.clients)->default_value(cfg.clients),
      "concurrent simulated clients (1..100000)");
  cli::add_threads_option(options, &cfg.threads, "client threads; 0: one per core");
  add("path", po::value<std::string>()->default_value("thesis"),
      "a path file (CSV), or thesis, orbit, pan, zoom, random");
  add("frames", po::value<int>(&cfg.frames)->default_value(0),
      "frames per client; 0: one pass over the path");
  add("duration", po::value<double>(&cfg.duration_s)->default_value(0),
      "stop starting frames after this many seconds; 0: no limit");
  add("loop", po::value<std::string>()->default_value("closed"),
      "closed (next frame when the last is shown) or open (Poisson arrivals)");
  add("rate", po::value<double>(&cfg.rate)->default_value(cfg.rate),
      "open loop: frames per second per client");
  add("scheme", po::value<std::string>()->default_value("uv-bilinear"),
      "nearest, uv-bilinear, st-bilinear, quadrilinear, depth-corrected (through the dataset's "
      "depth maps: remote and room frames, or on-demand clients that fetch the maps' tiles too)");
  add("size", po::value<std::string>(), "frame size W or WxH (default: the dataset's image size)");
  add("focus", po::value<std::string>()->default_value("plane"),
      "every frame's focal plane: plane (the dataset's own), recommended (the one it recommends), "
      "depth=F (the plane z = -F, scene units) or disparity=D (pixels per camera step)");
  add("encoding", po::value<std::string>()->default_value("raw"), "remote frames: raw or jpeg");
  add("quality", po::value<int>(&cfg.model.frame.jpeg_quality)->default_value(90),
      "remote JPEG frames: quality");
  add("subsampling", po::value<std::string>()->default_value("420"),
      "remote JPEG frames: 420 or 444");
  add("cache-bytes", po::value<std::size_t>(&cfg.model.cache_bytes)->default_value(0),
      "on-demand cache, bytes of decoded pixels; 0: three frames' footprints");
  add("cache-images", po::value<int>()->default_value(0),
      "on-demand cache in whole images' worth (overrides --cache-bytes)");
  add("prefetch", po::value<std::string>()->default_value("kalman"),
      "on-demand prefetch: none, velocity, kalman");
  add("prefetch-horizon", po::value<int>(&cfg.model.prefetch_horizon)->default_value(2),
      "predicted frames to prefetch");
  add("prefetch-limit", po::value<int>(&cfg.model.prefetch_limit)->default_value(64),
      "prefetch requests in flight at most");
  add("timeout", po::value<int>()->default_value(30000), "per-request timeout, ms");
  add("seed", po::value<std::uint64_t>(&cfg.seed)->default_value(1), "open-loop arrival seed");
  add("out", po::value<std::string>()->default_value("out/loadgen"),
      "directory for frames.csv, summary.csv and saved frames");
  add("save-frames", po::value<int>(&cfg.save_frames)->default_value(3),
      "frames of client 0 to save as PNG, per mode");
  cli::add_quiet_option(options);
  cli::add_log_level_option(options);
  po::variables_map vm;
  if (!cli::parse(argc, argv, options, vm)) return 0;
  cli::setup_logging(vm);

  try {
    cfg.servers = client::parse_endpoints(vm["server"].as<std::string>());
  } catch (const Error& e) {
    throw cli::UsageError(std::string("--server: ") + e.what());
  }
  if (vm.count("token-file")) {
    if (!cfg.token.empty()) throw cli::UsageError("give --token or --token-file, not both");
    cfg.token = auth::read_token_file(vm["token-file"].as<std::string>());
  }
  if (vm.count("tls-ca")) {
    client::TlsOptions tls{
        .ca_file = vm["tls-ca"].as<std::string>(), .certificate_file = {}, .key_file = {}};
    if (vm.count("tls-cert")) tls.certificate_file = vm["tls-cert"].as<std::string>();
    if (vm.count("tls-key")) tls.key_file = vm["tls-key"].as<std::string>();
    if (tls.certificate_file.empty() != tls.key_file.empty())
      throw cli::UsageError("--tls-cert and --tls-key go together");
    cfg.tls = client::make_tls_context(tls);
  } else if (vm.count("tls-cert") || vm.count("tls-key")) {
    throw cli::UsageError("--tls-cert and --tls-key need --tls-ca (TLS)");
  }
  if (vm.count("http-tiles")) {
    try {
      cfg.http_tiles = client::parse_endpoints(vm["http-tiles"].as<std::string>());
    } catch (const Error& e) {
      throw cli::UsageError(std::string("--http-tiles: ") + e.what());
    }
  }
  if (cfg.http_pipeline < 1 || cfg.http_pipeline > 1024)
    throw cli::UsageError("--http-pipeline must be 1..1024");
  if (cfg.reconnect.max_attempts < 0 || cfg.reconnect.max_attempts > 1000)
    throw cli::UsageError("--reconnect-attempts must be 0..1000");
  cfg.reconnect.initial_delay = std::chrono::milliseconds(vm["reconnect-delay"].as<int>());
  cfg.reconnect.max_delay = std::chrono::milliseconds(vm["reconnect-max-delay"].as<int>());
  if (cfg.reconnect.initial_delay.count() < 1 ||
      cfg.reconnect.max_delay < cfg.reconnect.initial_delay)
    throw cli::UsageError("--reconnect-delay must be positive, --reconnect-max-delay no less");
  const long files = cli::raise_open_file_limit();
  if (files > 0 && files < cfg.clients + 64) {
    throw Error("the open-file limit (" + std::to_string(files) + ") is too low for " +
                std::to_string(cfg.clients) + " clients: raise it (ulimit -n)");
  }
  if (cfg.clients < 1 || cfg.clients > 100000) throw cli::UsageError("--clients must be 1..100000");
  if (cfg.threads < 0 || cfg.threads > 1024) throw cli::UsageError("--threads must be 0..1024");
  if (cfg.frames < 0) throw cli::UsageError("--frames must not be negative");
  if (!(cfg.duration_s >= 0)) throw cli::UsageError("--duration must not be negative");
  const std::string loop = vm["loop"].as<std::string>();
  if (loop != "closed" && loop != "open") throw cli::UsageError("--loop must be closed or open");
  cfg.loop = loop == "open" ? Loop::kOpen : Loop::kClosed;
  if (cfg.loop == Loop::kOpen && !(cfg.rate > 0)) throw cli::UsageError("--rate must be positive");
  cfg.model.scheme = parse_scheme(vm["scheme"].as<std::string>());
  try {
    cfg.focus = parse_focus(vm["focus"].as<std::string>());
  } catch (const Error& e) {
    throw cli::UsageError(std::string("--focus: ") + e.what());
  }
  if (cfg.focus.kind == FocusSpec::Kind::kAuto)
    throw cli::UsageError(
        "--focus auto chooses a plane from the images: lfrender and lfbench take it");
  if (vm.count("size")) {
    const Size2 size = parse_size(vm["size"].as<std::string>());
    cfg.width = size.width;
    cfg.height = size.height;
  }
  const std::string encoding = vm["encoding"].as<std::string>();
  if (encoding != "raw" && encoding != "jpeg")
    throw cli::UsageError("--encoding must be raw or jpeg");
  cfg.model.frame.encoding =
      encoding == "jpeg" ? protocol::ImageEncoding::kJpeg : protocol::ImageEncoding::kRaw;
  if (cfg.model.frame.jpeg_quality < 1 || cfg.model.frame.jpeg_quality > 100)
    throw cli::UsageError("--quality must be 1..100");
  const std::string subsampling = vm["subsampling"].as<std::string>();
  if (subsampling != "420" && subsampling != "444")
    throw cli::UsageError("--subsampling must be 420 or 444");
  cfg.model.frame.subsampling =
      subsampling == "444" ? protocol::Subsampling::k444 : protocol::Subsampling::k420;
  cfg.model.prefetch = client::parse_prefetch_mode(vm["prefetch"].as<std::string>());
  if (cfg.model.prefetch_horizon < 1 || cfg.model.prefetch_limit < 1)
    throw cli::UsageError("prefetch horizon and limit must be positive");
  const int timeout = vm["timeout"].as<int>();
  if (timeout < 1) throw cli::UsageError("--timeout must be positive");
  cfg.model.timeout = std::chrono::milliseconds(timeout);
  cfg.progress = !cli::quiet(vm);

  const std::string path = vm["path"].as<std::string>();
  if (path == "thesis" || path == "orbit" || path == "pan" || path == "zoom" || path == "random") {
    client::PathSpec spec;
    spec.kind = client::parse_path_kind(path);
    cfg.path = client::generate_path(spec);
  } else {
    cfg.path = client::read_path(path);
  }

  std::vector<client::Mode> modes;
  const std::string mode = vm["mode"].as<std::string>();
  const bool room_run = mode == "room";
  if (room_run) {
    if (rooms.controllers < 1) throw cli::UsageError("--controllers must be at least 1");
    if (rooms.room_size < 0) throw cli::UsageError("--room-size must not be negative");
    const int size = rooms.room_size > 0 ? std::min(rooms.room_size, cfg.clients) : cfg.clients;
    if (rooms.controllers > size) {
      throw cli::UsageError("--controllers " + std::to_string(rooms.controllers) +
                            " do not fit rooms of " + std::to_string(size) + " members");
    }
    modes = {client::Mode::kRemote};  // one run, of rooms
  } else if (mode == "all") {
    modes = {client::Mode::kLocal, client::Mode::kRemote, client::Mode::kOnDemand};
  } else {
    modes = {client::parse_mode(mode)};
  }
  if (needs_depth(cfg.model.scheme)) {
    // Local clients download the images alone, and members that want the views alone render
    // from nothing.
    for (const client::Mode m : modes) {
      if (m == client::Mode::kOnDemand && !cfg.http_tiles.empty()) {
        throw cli::UsageError("--scheme " + to_string(cfg.model.scheme) +
                              " needs the depth maps' tiles, which --http-tiles does not serve "
                              "(the HTTP listener serves images only)");
      }
      if (m == client::Mode::kLocal || (room_run && rooms.views_only)) {
        throw cli::UsageError(
            "--scheme " + to_string(cfg.model.scheme) +
            " needs the depth maps, which remote and on-demand clients get: " +
            (room_run ? std::string("--room-views members") : client::to_string(m) + " clients") +
            " render themselves from the images alone");
      }
    }
  }

  const std::filesystem::path out = vm["out"].as<std::string>();
  std::filesystem::create_directories(out);
  cfg.frames_dir = out / "frames";
  if (cfg.save_frames > 0) std::filesystem::create_directories(cfg.frames_dir);

  cfg.cache_images = vm["cache-images"].as<int>();
  if (cfg.cache_images < 0) throw cli::UsageError("--cache-images must not be negative");
  std::vector<RunResult> runs;
  std::vector<Summary> summaries;
  int unreachable = 0;
  for (const client::Mode m : modes) {
    spdlog::info("{}: {} clients, {} loop, path {} ({} points), scheme {}, focus {}{}",
                 room_run ? "room" : client::to_string(m), cfg.clients, loop, cfg.path.name,
                 cfg.path.points.size(), to_string(cfg.model.scheme), to_string(cfg.focus),
                 m == client::Mode::kOnDemand
                     ? ", prefetch " + client::to_string(cfg.model.prefetch)
                     : std::string());
    const auto started = std::chrono::steady_clock::now();
    try {
      runs.push_back(room_run ? run_rooms(cfg, rooms) : run_mode(cfg, m));
    } catch (const Error& e) {
      // This mode could not run (the server gone, say): its clients' rows say why, and the
      // modes before it keep what they measured.
      std::cerr << "lfloadgen: error: " << client::to_string(m) << ": " << e.what() << "\n";
      const double elapsed_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started)
              .count();
      runs.push_back(failed_mode(cfg, m, e.what(), elapsed_ms));
      ++unreachable;
    }
    summaries.push_back(summarize(runs.back()));
    // Written after every mode, each file atomically: a run cut short leaves whole files.
    write_frames_csv(out / "frames.csv", runs);
    write_summary_csv(out / "summary.csv", summaries);
  }
  std::cout << summary_table(summaries);
  std::cout << "frames: " << (out / "frames.csv").string()
            << "\nsummary: " << (out / "summary.csv").string() << "\n";
  if (unreachable == static_cast<int>(modes.size())) return cli::kExitFailure;
  int failed = 0;
  for (const Summary& s : summaries) failed += s.failed_clients;
  return failed > 0 ? kExitClientsFailed : 0;
}

int path_command(int argc, const char* const* argv) {
  client::PathSpec spec;
  po::options_description options(
      "lfloadgen path --kind KIND --output FILE [options]\n\n"
      "Writes a navigation path (docs/client.md): the thesis's recorded path, coherent orbit,\n"
      "pan and zoom paths, or random jumps.\n\noptions");
  auto add = options.add_options();
  add("help,h", "show this help");
  add("kind", po::value<std::string>()->required(), "thesis, orbit, pan, zoom or random");
  add("output,o", po::value<std::string>()->required(), "the CSV file to write");
  add("points", po::value<int>(&spec.points)->default_value(spec.points),
      "viewpoints (not for thesis)");
  add("interval", po::value<double>(&spec.frame_interval_s)->default_value(spec.frame_interval_s),
      "seconds between viewpoints");
  add("radius", po::value<double>(&spec.radius)->default_value(spec.radius),
      "orbit radius, pan half-length, in grid half-extents");
  add("depth", po::value<double>(&spec.depth)->default_value(spec.depth),
      "Vz of orbit, pan and random paths");
  add("zoom-from", po::value<double>(&spec.zoom_from)->default_value(spec.zoom_from),
      "zoom: first Vz");
  add("zoom-to", po::value<double>(&spec.zoom_to)->default_value(spec.zoom_to), "zoom: last Vz");
  add("seed", po::value<std::uint64_t>(&spec.seed)->default_value(spec.seed), "random paths: seed");
  po::variables_map vm;
  if (!cli::parse(argc, argv, options, vm)) return 0;
  spec.kind = client::parse_path_kind(vm["kind"].as<std::string>());
  if (spec.points < 2 || spec.points > 10'000'000)
    throw cli::UsageError("--points must be 2..10000000");
  if (!(spec.depth > -1) || !(spec.zoom_from > -1) || !(spec.zoom_to > -1)) {
    throw cli::UsageError("Vz must be greater than -1 (in front of the focal plane)");
  }
  const client::Path path = client::generate_path(spec);
  client::write_path(vm["output"].as<std::string>(), path);
  std::cout << vm["output"].as<std::string>() << ": " << path.points.size() << " points\n";
  return 0;
}

}  // namespace
}  // namespace lf::loadgen

int main(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "path") == 0) {
    return lf::cli::run("lfloadgen path",
                        [&] { return lf::loadgen::path_command(argc - 1, argv + 1); });
  }
  if (argc >= 2 && std::strcmp(argv[1], "run") == 0) {
    return lf::cli::run("lfloadgen", [&] { return lf::loadgen::run_command(argc - 1, argv + 1); });
  }
  return lf::cli::run("lfloadgen", [&] { return lf::loadgen::run_command(argc, argv); });
}
