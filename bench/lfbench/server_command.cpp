// lfbench server: the server measured on loopback. On-demand fetches of stored tiles from lfserver
// against nginx serving the same bytes as files to wrk, at the same concurrency and with as many
// worker processes as lfserver has event loops; remote renders per second and per core; and the
// CPU time each server spends per request. Tables as CSV into --out, and a report.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <functional>
#include <iostream>
#include <set>
#include <sstream>

#include "cli/cli.h"
#include "common/file_io.h"
#include "common/machine.h"
#include "common/parallel.h"
#include "common/parse.h"
#include "lfbench/commands.h"
#include "lfbench/render_bench.h"
#include "lfbench/server_bench.h"
#include "lfbench/syscalls.h"
#include "lfbench/table.h"

namespace lf::lfbench {

namespace po = boost::program_options;
namespace fs = std::filesystem;
namespace proto = protocol;
using namespace lf::bench;

namespace {

std::vector<int> int_list(const std::string& option, const std::string& text, int lo, int hi) {
  std::vector<int> values;
  try {
    for (const std::string& item : parse_list(text))
      values.push_back(static_cast<int>(parse_int(item, lo, hi)));
  } catch (const Error& e) {
    throw cli::UsageError("--" + option + ": " + e.what());
  }
  if (values.empty()) throw cli::UsageError("--" + option + " needs at least one value");
  return values;
}

double per_request_us(double seconds, std::uint64_t requests) {
  return requests == 0 ? 0.0 : seconds * 1e6 / static_cast<double>(requests);
}

std::string mb_per_s(std::uint64_t bytes, double seconds) {
  return fixed(static_cast<double>(bytes) / seconds / 1e6, 2);
}

// Of repeated measurements of one case, the one of median rate (the upper median of an even count).
template <class T>
const T& median_run(const std::vector<T>& runs,
                    const std::function<const Measurement&(const T&)>& load) {
  std::vector<const T*> sorted;
  for (const T& r : runs) sorted.push_back(&r);
  std::sort(sorted.begin(), sorted.end(), [&](const T* a, const T* b) {
    return load(*a).requests_per_s() < load(*b).requests_per_s();
  });
  return *sorted[sorted.size() / 2];
}

// The columns every load shares: the median run's rates, CPU per request on both sides and how
// busy each side was, with the spread of the rate over the runs.
std::vector<std::string> load_cells(const Measurement& m, const std::vector<double>& rates,
                                    bool latency) {
  const auto cpu_us = [&](double s) { return fixed(per_request_us(s, m.requests), 2); };
  return {std::to_string(rates.size()),
          std::to_string(m.requests),
          fixed(m.seconds, 2),
          fixed(m.requests_per_s(), 0),
          fixed(*std::min_element(rates.begin(), rates.end()), 0),
          fixed(*std::max_element(rates.begin(), rates.end()), 0),
          mb_per_s(m.payload_bytes, m.seconds),
          mb_per_s(m.wire_bytes, m.seconds),
          latency ? fixed(m.latency_mean_us, 1) : "",
          latency ? fixed(m.latency_p50_us, 0) : "",
          latency ? fixed(m.latency_p99_us, 0) : "",
          cpu_us(m.server_cpu.total_s()),
          cpu_us(m.server_cpu.user_s),
          cpu_us(m.server_cpu.system_s),
          fixed(m.server_cpu.total_s() / m.seconds, 2),
          cpu_us(m.client_cpu.total_s()),
          fixed(m.client_cpu.total_s() / m.seconds, 2)};
}

const std::vector<std::string> kLoadColumns = {"runs",
                                               "requests",
                                               "seconds",
                                               "requests_per_s",
                                               "requests_per_s_min",
                                               "requests_per_s_max",
                                               "payload_mb_per_s",
                                               "wire_mb_per_s",
                                               "latency_us_mean",
                                               "latency_us_p50",
                                               "latency_us_p99",
                                               "server_cpu_us_per_request",
                                               "server_user_us_per_request",
                                               "server_system_us_per_request",
                                               "server_cores_busy",
                                               "client_cpu_us_per_request",
                                               "client_cores_busy"};

std::vector<std::string> concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// ---- Setting up ------------------------------------------------------------------------------

po::options_description server_options() {
  po::options_description options(
      "lfbench server [options]\n\n"
      "Measures lfserver on loopback: on-demand fetches of stored tiles against nginx serving the\n"
      "same bytes as files to wrk (same connections, as many nginx workers as lfserver loops);\n"
      "remote renders per second and per core, raw and JPEG q90; CPU time per request of each\n"
      "server; with --tables cache, remote renders, cache hit rate and the server's memory at\n"
      "each --cache-sizes (and of a --compare-lfserver build in the same run). Prints the tables\n"
      "and writes them as CSV into --out (server-*.csv).\n\noptions");
  // --threads is not the cli helper's: it lists the server's thread counts to measure.
  auto add = options.add_options();
  add("help,h", "show this help");
  add("out,o", po::value<std::string>()->default_value("out/bench"),
      "directory for the CSVs, the report and scratch files");
  add("cache", po::value<std::string>(),
      "directory of generated datasets (default: --out, shared with lfbench render)");
  add("dataset", po::value<std::string>(),
      "the dataset to serve (default: generated like lfgen synth's default)");
  add("tables", po::value<std::string>()->default_value("fetch,render,fronts"),
      "tables to make: fetch, render, fronts (through HAProxy and an nginx cache, at the first "
      "thread count), cache (the --cache-bytes sweep), transports (the client library's tile "
      "sources: protocol, HTTP, HTTP through an nginx cache)");
  add("threads", po::value<std::string>(),
      "lfserver event loops = nginx workers, a list (default 1,2)");
  add("connections", po::value<std::string>(), "fetch connections, a list (default 1,8,64)");
  add("windows", po::value<std::string>(),
      "fetch requests in flight per connection, a list (default 1,16)");
  add("render-connections", po::value<std::string>(), "render connections, a list (default 1,8)");
  add("sizes", po::value<std::string>(), "square frame sizes of the renders (default 256,512)");
  add("client-threads", po::value<int>()->default_value(0),
      "threads of each load generator (ours and wrk's -t); 0: as many as the server's");
  add("duration", po::value<int>(),
      "seconds per measurement (default 4; wrk counts whole seconds)");
  add("repeats", po::value<int>(), "measurements per case, the median reported (default 3)");
  add("warmup", po::value<double>(),
      "seconds of load before each of our measurements (default 0.5)");
  add("lfserver", po::value<std::string>(), "the lfserver program (default: beside lfbench)");
  add("cache-sizes", po::value<std::string>(),
      "lfserver --cache-bytes of the cache table, MiB, a list (default 1,8,16,32,64,256); its "
      "renders at the first --sizes with the last --render-connections and --threads");
  add("compare-lfserver", po::value<std::string>(),
      "another lfserver program (another build) measured beside --lfserver in the fetch table "
      "(its rows \"lfserver-compared\", every run alternating with the others) and in the cache "
      "table (each size on both in turn)");
  add("syscalls",
      "the fetch table's system calls per request too: one more load of each case and server "
      "with strace -c attached (server-syscalls.csv; the traced load's rate is not reported)");
  add("nginx", po::value<std::string>()->default_value("nginx"),
      "nginx (looked up on PATH and in /usr/sbin)");
  add("wrk", po::value<std::string>()->default_value("wrk"), "wrk (looked up on PATH)");
  add("haproxy", po::value<std::string>()->default_value("haproxy"),
      "HAProxy, for the fronts table (looked up on PATH and in /usr/sbin)");
  add("nginx-sendfile", "nginx with sendfile on (default off: faster for files this small)");
  add("quick",
      "a tiny dataset and one-second runs: a smoke test of every table, not a measurement");
  cli::add_quiet_option(options);
  cli::add_log_level_option(options);
  return options;
}

// A run as the command line asks for it: the settings, the tables, and whether nginx is measured.
struct Run {
  ServerBenchSettings s;
  std::set<std::string> tables;  // fetch, render, fronts
  bool baseline = false;         // the fetch table with nginx's rows: nginx and wrk were found
  bool wants(const char* table) const { return tables.count(table) > 0; }
};

// The load's settings: the lists of cases, the measurement window, the tables.
void read_load_settings(const po::variables_map& vm, Run& run) {
  ServerBenchSettings& s = run.s;
  const auto list = [&](const char* name, const char* normal, const char* quick, int lo, int hi) {
    return int_list(name, vm.count(name) ? vm[name].as<std::string>() : (s.quick ? quick : normal),
                    lo, hi);
  };
  s.threads = list("threads", "1,2", "1", 1, 256);
  s.connections = list("connections", "1,8,64", "2", 1, 4096);
  s.windows = list("windows", "1,16", "1,4", 1, 64);
  s.render_connections = list("render-connections", "1,8", "2", 1, 4096);
  s.sizes = list("sizes", "256,512", "32", 1, 4096);
  s.cache_mib = list("cache-sizes", "1,8,16,32,64,256", "1,64", 1, 1 << 20);
  s.client_threads = vm["client-threads"].as<int>();
  if (s.client_threads < 0 || s.client_threads > 64) {
    throw cli::UsageError("--client-threads must be 0..64");
  }
  s.duration_s = vm.count("duration") ? vm["duration"].as<int>() : (s.quick ? 1 : 4);
  if (s.duration_s < 1 || s.duration_s > 3600) {
    throw cli::UsageError("--duration must be 1..3600 seconds");
  }
  s.repeats = vm.count("repeats") ? vm["repeats"].as<int>() : (s.quick ? 1 : 3);
  if (s.repeats < 1 || s.repeats > 100) throw cli::UsageError("--repeats must be 1..100");
  s.nginx_sendfile = vm.count("nginx-sendfile") > 0;
  s.warmup_s = vm.count("warmup") ? vm["warmup"].as<double>() : (s.quick ? 0.2 : 0.5);
  if (!(s.warmup_s >= 0 && s.warmup_s <= 600)) {
    throw cli::UsageError("--warmup must be 0..600 seconds");
  }
  for (const std::string& t : parse_list(vm["tables"].as<std::string>())) {
    if (t != "fetch" && t != "render" && t != "fronts" && t != "cache" && t != "transports") {
      throw cli::UsageError("unknown table '" + t + "' (fetch, render, fronts, cache, transports)");
    }
    run.tables.insert(t);
  }
}

// The run from the command line, its programs found (lfserver must be, nginx and wrk may be).
Run read_run(const po::variables_map& vm, int argc, const char* const* argv) {
  Run run;
  ServerBenchSettings& s = run.s;
  s.quick = vm.count("quick") > 0;
  s.out_dir = vm["out"].as<std::string>();
  s.command = "lfbench " + cli::command_line(argc, argv);
  read_load_settings(vm, run);
  s.lfserver = vm.count("lfserver") ? fs::path(vm["lfserver"].as<std::string>())
                                    : fs::read_symlink("/proc/self/exe").parent_path() / "lfserver";
  if (find_program(s.lfserver.string()).empty()) {
    throw Error("no lfserver program at " + s.lfserver.string() + " (give --lfserver)");
  }
  if (vm.count("compare-lfserver")) {
    s.compare_lfserver = vm["compare-lfserver"].as<std::string>();
    if (find_program(s.compare_lfserver.string()).empty())
      throw Error("no lfserver program at " + s.compare_lfserver.string() +
                  " (--compare-lfserver)");
  }
  if (vm.count("syscalls")) {
    s.strace = find_program("strace");
    if (s.strace.empty()) throw Error("--syscalls needs strace (apt-get install strace)");
  }
  s.nginx = find_program(vm["nginx"].as<std::string>(), {"/usr/sbin", "/usr/local/sbin"});
  s.wrk = find_program(vm["wrk"].as<std::string>());
  s.haproxy = find_program(vm["haproxy"].as<std::string>(), {"/usr/sbin", "/usr/local/sbin"});
  run.baseline = run.wants("fetch") && !s.nginx.empty() && !s.wrk.empty();
  return run;
}

// The dataset: the one given, or lfbench render's default (generated once, then reused).
Dataset open_dataset(const po::variables_map& vm, const ServerBenchSettings& s) {
  if (vm.count("dataset")) {
    return Dataset::open(vm["dataset"].as<std::string>(), Verify::kStructure);
  }
  RenderBenchSettings generation;
  generation.cache_dir = vm.count("cache") ? fs::path(vm["cache"].as<std::string>()) : s.out_dir;
  generation.threads = hardware_threads();
  generation.progress = !cli::quiet(vm);
  generation.command = s.command;
  return cached_synthetic_dataset(generation, s.quick ? "quick" : "default",
                                  runtime_dataset_params(s.quick));
}

// The run's circumstances: what a reader needs to judge every figure below.
std::string circumstances(const Run& run, const Dataset& dataset,
                          const std::vector<StoredTile>& tiles) {
  const ServerBenchSettings& s = run.s;
  const double tile_bytes = mean_tile_bytes(tiles);
  std::ostringstream report;
  const Machine machine = describe_machine();
  const SlabGeometry& g = dataset.geometry();
  report << "lfbench server" << (s.quick ? " (quick: a smoke test, not a measurement)" : "") << "\n"
         << "command: " << s.command << "\n"
         << "machine: " << machine.cpu_model << ", " << machine.cores << " cores, load average "
         << machine.load_average << " at start\n"
         << "dataset: " << s.dataset.string() << ": " << g.cameras_u << "x" << g.cameras_v
         << " cameras, " << g.image_width << "x" << g.image_height << " px, "
         << to_string(dataset.spec().encoding) << ", " << tiles.size() << " stored tiles of "
         << fixed(tile_bytes, 0) << " bytes on average\n"
         << "load generators: "
         << (s.client_threads == 0 ? std::string("as many threads as the server")
                                   : std::to_string(s.client_threads) + " thread(s)")
         << " each, on the same machine as the servers; " << s.duration_s << " s per measurement, "
         << s.repeats << " measurements per case (the median reported)\n";
  if (run.wants("fetch")) {
    report << "baseline: "
           << (run.baseline ? s.nginx.string() + " and " + s.wrk.string()
                            : std::string("skipped: ") + (s.nginx.empty() ? "no nginx" : "") +
                                  (s.nginx.empty() && s.wrk.empty() ? " and " : "") +
                                  (s.wrk.empty() ? "no wrk" : "") +
                                  " installed (scripts/install-deps --bench)")
           << "\n";
  }
  return report.str();
}

// ---- Measuring -------------------------------------------------------------------------------

// The tables, filled as the run goes.
struct Tables {
  Table fetch{"On-demand fetches of stored tiles: lfserver (our client) and nginx (wrk), loopback",
              concat({"server", "threads", "connections", "window", "client", "client_threads"},
                     kLoadColumns)};
  Table ratio{
      "lfserver against nginx, the same tiles, threads and connections",
      {"threads", "connections", "window", "lfserver_requests_per_s", "nginx_requests_per_s",
       "ratio", "lfserver_cpu_us_per_request", "nginx_cpu_us_per_request", "cpu_ratio",
       "floor_requests_per_s", "lfserver_of_floor", "nginx_of_floor", "floor_cpu_us_per_request",
       "floor_io_uring_requests_per_s", "floor_io_uring_cpu_us_per_request"}};
  Table syscalls{
      "System calls per request: strace -c on the server's processes for one more load of each "
      "fetch case (traced, the server runs several times slower; its rate is not reported)",
      {"server", "threads", "connections", "window", "requests", "syscalls_per_request",
       "failed_per_request", "calls_per_request"}};
  Table renders{"Remote renders, thesis path, uv-bilinear, closed loop",
                concat({"threads", "size", "encoding", "connections", "client_threads"},
                       concat(kLoadColumns, {"renders_per_s_per_thread", "renders_per_server_cpu_s",
                                             "queued_us_p50", "cache_us_p50", "render_us_p50",
                                             "encode_us_p50", "frame_kb_mean", "jpeg_psnr_db"}))};
  Table fronts{
      "Through the fronts of a deployment: HAProxy (TCP) and an nginx cache (HTTP) in "
      "front of lfserver, against lfserver direct; one request in flight per connection",
      concat({"path", "request", "threads", "connections", "client"},
             concat(kLoadColumns, {"rate_vs_direct", "cpu_vs_direct"}))};
  Table transports{
      "The client library's transports: stored tiles as StoredParts from ConnectionTileSource "
      "(protocol) and HttpTileSource (lfserver's HTTP listener, an nginx cache in front), one "
      "connection per source",
      concat({"transport", "path", "threads", "sources", "window"},
             concat(kLoadColumns, {"cpu_us_per_request", "rate_vs_protocol", "cpu_vs_protocol"}))};
  Table cache{"Remote renders by lfserver --cache-bytes, uv-bilinear, JPEG q90, closed loop",
              {"lfserver", "cache_mib", "threads", "size", "connections", "frames_per_s",
               "frames_per_s_per_client", "hit_rate", "tile_lookups_per_frame", "cache_us_p50",
               "rss_mb", "peak_rss_mb"}};
};

// The servers of one thread count, and what their loads fetch and render.
struct Servers {
  const ServerBenchSettings& s;  // client_threads as this thread count's
  int threads = 1;
  const ServerUnderTest& lfserver;
  const ServerUnderTest* compared = nullptr;  // --compare-lfserver's, or none
  const ServerUnderTest* nginx = nullptr;     // without the baseline, none
  fs::path nginx_dir;
  const std::vector<StoredTile>& tiles;
  // The floor servers (floor_server.cpp: epoll, then io_uring where built), at one thread only.
  std::vector<std::pair<std::string, const ServerUnderTest*>> floors;
};

// One fetch case, lfserver's, nginx's and the floor servers' measurements alternating so that a
// change in the machine's load falls on all alike: a row of the fetch table per server, and of
// the ratio's. The floors (at one thread) say what this machine allows at most.
void fetch_case(const Servers& at, int connections, int window, Tables& out) {
  const ServerBenchSettings& s = at.s;
  const std::string t = std::to_string(at.threads), c = std::to_string(connections),
                    w = std::to_string(window);
  const std::string ct = std::to_string(std::min(s.client_threads, connections));
  spdlog::info("fetch: {} threads, {} connections, window {}", at.threads, connections, window);
  // Every server of the case with its load, lfserver first, nginx second when it runs.
  struct Row {
    std::string name, client;
    const ServerUnderTest* server;
    std::function<Measurement(const ServerBenchSettings&)> measure;
    std::vector<Measurement> runs{};
    std::vector<double> rates{};
  };
  const auto ours = [&](const ServerUnderTest& server) {
    return [&](const ServerBenchSettings& settings) {
      return fetch_from_lfserver(settings, server, at.tiles, connections, window);
    };
  };
  std::vector<Row> rows;
  rows.push_back({"lfserver", "lfbench", &at.lfserver, ours(at.lfserver)});
  if (at.nginx != nullptr) {
    rows.push_back({"nginx", "wrk", at.nginx, [&](const ServerBenchSettings& settings) {
                      return fetch_over_http(settings, *at.nginx, at.tiles, TilePaths::kFiles,
                                             at.nginx_dir, connections, window);
                    }});
  }
  if (at.compared != nullptr) {
    rows.push_back({"lfserver-compared", "lfbench", at.compared, ours(*at.compared)});
  }
  const std::size_t first_floor = rows.size();
  for (const auto& [name, floor] : at.floors) {
    rows.push_back({name, "lfbench", floor, ours(*floor)});
  }
  for (int run = 0; run < s.repeats; ++run) {
    for (Row& row : rows) {
      row.runs.push_back(row.measure(s));
      row.rates.push_back(row.runs.back().requests_per_s());
    }
  }
  const auto itself = [](const Measurement& m) -> const Measurement& { return m; };
  for (const Row& row : rows) {
    // wrk reports no latency when pipelining.
    const bool latency = row.server != at.nginx || window == 1;
    out.fetch.add_row(
        concat({row.name, t, c, w, row.client, ct},
               load_cells(median_run<Measurement>(row.runs, itself), row.rates, latency)));
  }
  if (!s.strace.empty()) {
    // Untraced runs first: a trace slows a server down, and its rate would mean nothing.
    ServerBenchSettings traced = s;
    traced.warmup_s = 0;  // the trace counts from the first request: so do the requests
    for (const Row& row : rows) {
      const std::vector<pid_t> pids = row.server->serving_processes();
      if (pids.empty()) continue;
      Measurement m;
      const SyscallCounts counts =
          count_syscalls(s.strace, pids, s.out_dir / "server-run" / "strace.txt",
                         [&] { m = row.measure(traced); });
      const double n = static_cast<double>(std::max<std::uint64_t>(m.requests, 1));
      out.syscalls.add_row({row.name, t, c, w, std::to_string(m.requests),
                            fixed(static_cast<double>(counts.total) / n, 2),
                            fixed(static_cast<double>(counts.total_errors) / n, 2),
                            per_request_text(counts, m.requests)});
    }
  }
  const Measurement& mine = median_run<Measurement>(rows.front().runs, itself);
  std::vector<const Measurement*> least;
  for (std::size_t f = first_floor; f < rows.size(); ++f) {
    least.push_back(&median_run<Measurement>(rows[f].runs, itself));
  }
  if (at.nginx == nullptr) return;
  const Measurement& other = median_run<Measurement>(rows[1].runs, itself);
  const double mine_cpu = per_request_us(mine.server_cpu.total_s(), mine.requests);
  const double other_cpu = per_request_us(other.server_cpu.total_s(), other.requests);
  std::vector<std::string> ratio{t,
                                 c,
                                 w,
                                 fixed(mine.requests_per_s(), 0),
                                 fixed(other.requests_per_s(), 0),
                                 fixed(mine.requests_per_s() / other.requests_per_s(), 2),
                                 fixed(mine_cpu, 2),
                                 fixed(other_cpu, 2),
                                 fixed(mine_cpu / other_cpu, 2)};
  std::vector<std::string> floor_cells(6);
  for (std::size_t f = 0; f < least.size(); ++f) {
    const double rate = least[f]->requests_per_s();
    const std::string cpu =
        fixed(per_request_us(least[f]->server_cpu.total_s(), least[f]->requests), 2);
    if (f == 0) {
      floor_cells[0] = fixed(rate, 0);
      floor_cells[1] = fixed(mine.requests_per_s() / rate, 2);
      floor_cells[2] = fixed(other.requests_per_s() / rate, 2);
      floor_cells[3] = cpu;
    } else {
      floor_cells[4] = fixed(rate, 0);
      floor_cells[5] = cpu;
    }
  }
  out.ratio.add_row(concat(ratio, floor_cells));
}

// The fetch table at one thread count: nginx started beside lfserver when the baseline runs
// (its files read once into its cache), then every connection count and window.
void fetch_table(const Run& run, Servers at, const fs::path& scratch, const fs::path& root,
                 Tables& out) {
  std::unique_ptr<ServerUnderTest> nginx;
  if (run.baseline) {
    at.nginx_dir = scratch / ("nginx-" + std::to_string(at.threads));
    nginx = start_nginx(at.s, at.nginx_dir, root, at.threads);
    verify_nginx_files(nginx->port(), at.tiles);
    ServerBenchSettings warm = at.s;
    warm.duration_s = 1;
    // Its files into nginx's cache.
    fetch_over_http(warm, *nginx, at.tiles, TilePaths::kFiles, at.nginx_dir,
                    at.s.connections.back(), 1);
    at.nginx = nginx.get();
  }
  std::vector<std::unique_ptr<ServerUnderTest>> floors;
  if (at.threads == 1) {
    const std::size_t reply_bytes = static_cast<std::size_t>(mean_tile_bytes(at.tiles) + 0.5);
    for (const std::string io : {"epoll", "io_uring"}) {
      if (io == "io_uring" && !floor_server_has_io_uring()) continue;
      floors.push_back(start_floor_server(scratch / ("floor-" + io), io, reply_bytes));
      at.floors.emplace_back("floor-" + io, floors.back().get());
    }
  }
  for (const int connections : at.s.connections) {
    for (const int window : at.s.windows) fetch_case(at, connections, window, out);
  }
}

// One render case: its measurements, the median's row of the render table.
void render_case(const Servers& at, const Dataset& dataset, int size, proto::ImageEncoding encoding,
                 int connections, Table& renders) {
  const ServerBenchSettings& s = at.s;
  const std::string e = encoding == proto::ImageEncoding::kRaw ? "raw" : "jpeg-q90";
  spdlog::info("render: {} threads, {} px, {}, {} connections", at.threads, size, e, connections);
  std::vector<RenderMeasurement> runs;
  std::vector<double> rates;
  for (int run = 0; run < s.repeats; ++run) {
    runs.push_back(
        render_on_lfserver(s, at.lfserver, dataset, dataset.name(), size, encoding, connections));
    rates.push_back(runs.back().load.requests_per_s());
  }
  const RenderMeasurement& r = median_run<RenderMeasurement>(
      runs, [](const RenderMeasurement& x) -> const Measurement& { return x.load; });
  const Measurement& m = r.load;
  const double cpu_us = per_request_us(m.server_cpu.total_s(), m.requests);
  const double frame_kb = static_cast<double>(m.payload_bytes) /
                          static_cast<double>(std::max<std::uint64_t>(1, m.requests)) / 1e3;
  // The JPEG frames' error against the raw ones, the same viewpoints (every eighth of the path).
  const std::string psnr =
      encoding == proto::ImageEncoding::kJpeg
          ? fixed(jpeg_frame_psnr_db(at.lfserver, dataset, dataset.name(), size, 8), 2)
          : "";
  renders.add_row(concat(
      {std::to_string(at.threads), std::to_string(size), e, std::to_string(connections),
       std::to_string(std::min(s.client_threads, connections))},
      concat(load_cells(m, rates, true),
             {fixed(m.requests_per_s() / at.threads, 0), fixed(cpu_us > 0 ? 1e6 / cpu_us : 0, 0),
              fixed(r.queued_us_p50, 0), fixed(r.cache_us_p50, 0), fixed(r.render_us_p50, 0),
              fixed(r.encode_us_p50, 0), fixed(frame_kb, 1), psnr})));
}

// The render table at one thread count: every size, raw and JPEG, every connection count.
void render_table(const Servers& at, const Dataset& dataset, Table& renders) {
  for (const int size : at.s.sizes) {
    for (const proto::ImageEncoding encoding :
         {proto::ImageEncoding::kRaw, proto::ImageEncoding::kJpeg}) {
      for (const int connections : at.s.render_connections) {
        render_case(at, dataset, size, encoding, connections, renders);
      }
    }
  }
}

// wrk sends to the HTTP port: a view of lfserver whose port() is its HTTP listener's.
struct HttpView final : ServerUnderTest {
  const ServerUnderTest& server;
  explicit HttpView(const ServerUnderTest& s) : server(s) {}
  std::uint16_t port() const override { return server.http_port(); }
  CpuTime cpu() const override { return server.cpu(); }
  std::uint64_t resident_bytes() const override { return server.resident_bytes(); }
  std::uint64_t peak_resident_bytes() const override { return server.peak_resident_bytes(); }
};

// The fronts table: lfserver with its HTTP listener, HAProxy before its protocol port and an nginx
// cache before its HTTP port (warmed: every tile fetched once), at the first thread count. Tile
// fetches at every connection count and one remote render case (the first size, JPEG q90, the
// most render connections), each path's runs alternating with the others'. A row's CPU is that of
// every process on the path (proxy and lfserver); the ratios compare with lfserver direct over
// the protocol.
void fronts_table(const Run& run, const Dataset& dataset, const std::vector<StoredTile>& tiles,
                  Table& out) {
  ServerBenchSettings s = run.s;
  const int threads = s.threads.front();
  s.client_threads = s.client_threads == 0 ? threads : s.client_threads;
  const fs::path scratch = s.out_dir / "server-run" / "fronts";
  const auto lfserver = start_lfserver(s, scratch / "lfserver", threads, {"--http-port", "0"});
  verify_lfserver_tiles(lfserver->port(), tiles);
  std::unique_ptr<ServerUnderTest> haproxy, cache;
  if (!s.haproxy.empty()) {
    haproxy = start_haproxy(s, scratch / "haproxy", *lfserver);
    verify_lfserver_tiles(haproxy->port(), tiles);
  } else {
    spdlog::warn("fronts: no haproxy installed (scripts/install-deps): its rows are skipped");
  }
  const bool http = !s.wrk.empty();
  if (http && !s.nginx.empty()) {
    cache = start_nginx_cache(s, scratch / "nginx-cache", *lfserver);
    ServerBenchSettings warm = s;
    warm.duration_s = 1;
    fetch_over_http(warm, *cache, tiles, TilePaths::kUrls, scratch, 1, 1);
    fetch_over_http(warm, *cache, tiles, TilePaths::kUrls, scratch, s.connections.back(), 1);
  } else if (!http) {
    spdlog::warn("fronts: no wrk installed (scripts/install-deps --bench): HTTP rows are skipped");
  }

  struct Path {
    std::string name, request, client;
    std::function<Measurement()> measure;
  };
  const auto rows = [&](const std::vector<Path>& paths, const std::string& what) {
    std::vector<std::vector<Measurement>> runs(paths.size());
    std::vector<std::vector<double>> rates(paths.size());
    for (int r = 0; r < s.repeats; ++r) {
      for (std::size_t i = 0; i < paths.size(); ++i) {
        runs[i].push_back(paths[i].measure());
        rates[i].push_back(runs[i].back().requests_per_s());
      }
    }
    const auto itself = [](const Measurement& m) -> const Measurement& { return m; };
    const Measurement& direct = median_run<Measurement>(runs.front(), itself);
    const double direct_cpu = per_request_us(direct.server_cpu.total_s(), direct.requests);
    for (std::size_t i = 0; i < paths.size(); ++i) {
      const Path& p = paths[i];
      const Measurement& m = median_run<Measurement>(runs[i], itself);
      const double cpu = per_request_us(m.server_cpu.total_s(), m.requests);
      out.add_row(concat({p.name, p.request, std::to_string(threads), what, p.client},
                         concat(load_cells(m, rates[i], true),
                                {fixed(m.requests_per_s() / direct.requests_per_s(), 2),
                                 fixed(cpu / direct_cpu, 2)})));
    }
  };
  for (const int connections : s.connections) {
    spdlog::info("fronts: tile fetches, {} connections", connections);
    std::vector<Path> paths;
    paths.push_back({"lfserver", "tile (protocol)", "lfbench",
                     [&] { return fetch_from_lfserver(s, *lfserver, tiles, connections, 1); }});
    if (haproxy) {
      paths.push_back({"haproxy > lfserver", "tile (protocol)", "lfbench",
                       [&] { return fetch_from_lfserver(s, *haproxy, tiles, connections, 1); }});
    }
    if (http) {
      auto view = std::make_shared<HttpView>(*lfserver);
      paths.push_back({"lfserver", "tile (HTTP)", "wrk", [&, view] {
                         return fetch_over_http(s, *view, tiles, TilePaths::kUrls, scratch,
                                                connections, 1);
                       }});
    }
    if (cache) {
      paths.push_back({"nginx cache > lfserver", "tile (HTTP)", "wrk", [&] {
                         return fetch_over_http(s, *cache, tiles, TilePaths::kUrls, scratch,
                                                connections, 1);
                       }});
    }
    rows(paths, std::to_string(connections));
  }
  if (haproxy) {
    const int size = s.sizes.front(), connections = s.render_connections.back();
    spdlog::info("fronts: remote renders, {} px JPEG, {} connections", size, connections);
    const std::string request = std::to_string(size) + " px frame (JPEG q90)";
    std::vector<Path> paths;
    for (const ServerUnderTest* server : {lfserver.get(), haproxy.get()}) {
      paths.push_back({server == lfserver.get() ? "lfserver" : "haproxy > lfserver", request,
                       "lfbench", [&, server] {
                         return render_on_lfserver(s, *server, dataset, dataset.name(), size,
                                                   proto::ImageEncoding::kJpeg, connections)
                             .load;
                       }});
    }
    rows(paths, std::to_string(connections));
  }
}

// The transports table: the client library fetching every stored tile (cycling) as an application
// would, through ConnectionTileSource over the protocol, HttpTileSource to lfserver's HTTP
// listener and HttpTileSource through an nginx cache (warmed: every tile fetched once), at the
// first thread count; 1 and 8 sources of one connection each, 1 and 16 requests in flight per
// source (--quick: 2 sources, 1 and 4 in flight), each transport's runs alternating with the
// others'. CPU per request is the client's and every server process's (nginx and lfserver behind
// the cache); the ratios compare with the protocol in the same case.
void transports_table(const Run& run, const Dataset& dataset, const std::vector<StoredTile>& tiles,
                      Table& out) {
  ServerBenchSettings s = run.s;
  const int threads = s.threads.front();
  s.client_threads = s.client_threads == 0 ? threads : s.client_threads;
  const fs::path scratch = s.out_dir / "server-run" / "transports";
  const auto lfserver = start_lfserver(s, scratch / "lfserver", threads, {"--http-port", "0"});
  verify_lfserver_tiles(lfserver->port(), tiles);
  std::unique_ptr<ServerUnderTest> cache;
  if (!s.nginx.empty()) {
    cache = start_nginx_cache(s, scratch / "nginx-cache", *lfserver);
    warm_tile_cache(*cache, dataset, dataset.name(), tiles);
  } else {
    spdlog::warn("transports: no nginx installed (scripts/install-deps): its rows are skipped");
  }
  struct Path {
    Transport transport;
    std::string name;
    const ServerUnderTest* server;
  };
  std::vector<Path> paths = {{Transport::kProtocol, "lfserver", lfserver.get()},
                             {Transport::kHttpDirect, "lfserver", lfserver.get()}};
  if (cache) paths.push_back({Transport::kHttpCache, "nginx cache > lfserver", cache.get()});
  const auto itself = [](const Measurement& m) -> const Measurement& { return m; };
  const auto cpu_us = [](const Measurement& m) {
    return per_request_us(m.server_cpu.total_s() + m.client_cpu.total_s(), m.requests);
  };
  // Quick: a smoke test's lists, as the fetch table's.
  const std::vector<int> source_counts = s.quick ? std::vector<int>{2} : std::vector<int>{1, 8};
  const std::vector<int> windows = s.quick ? std::vector<int>{1, 4} : std::vector<int>{1, 16};
  for (const int sources : source_counts) {
    for (const int window : windows) {
      spdlog::info("transports: {} sources, {} in flight each", sources, window);
      std::vector<std::vector<Measurement>> runs(paths.size());
      std::vector<std::vector<double>> rates(paths.size());
      for (int r = 0; r < s.repeats; ++r) {
        for (std::size_t i = 0; i < paths.size(); ++i) {
          runs[i].push_back(fetch_with_tile_sources(s, *paths[i].server, paths[i].transport,
                                                    dataset, dataset.name(), tiles, sources,
                                                    window));
          rates[i].push_back(runs[i].back().requests_per_s());
        }
      }
      const Measurement& protocol = median_run<Measurement>(runs.front(), itself);
      for (std::size_t i = 0; i < paths.size(); ++i) {
        const Measurement& m = median_run<Measurement>(runs[i], itself);
        out.add_row(concat(
            {to_string(paths[i].transport), paths[i].name, std::to_string(threads),
             std::to_string(sources), std::to_string(window)},
            concat(load_cells(m, rates[i], true),
                   {fixed(cpu_us(m), 2), fixed(m.requests_per_s() / protocol.requests_per_s(), 2),
                    fixed(cpu_us(m) / cpu_us(protocol), 2)})));
      }
    }
  }
}

// One row of the cache table: `program` started with the cache size, a warm-up load (not
// counted: it fills the cache), then the measurements; the hit rate is the server's over them
// ("whole" when frames look up no tile: the light field is held whole).
void cache_case(const Run& run, const Dataset& dataset, const fs::path& program,
                const std::string& label, int mib, const fs::path& dir, Table& out) {
  ServerBenchSettings s = run.s;
  s.lfserver = program;
  const int threads = s.threads.back(), connections = s.render_connections.back();
  const int size = s.sizes.front();
  s.client_threads = s.client_threads == 0 ? threads : s.client_threads;
  spdlog::info("cache: {} lfserver, {} MiB, {} threads, {} px, {} connections", label, mib, threads,
               size, connections);
  const auto lfserver =
      start_lfserver(s, dir / (label + "-" + std::to_string(mib)), threads,
                     {"--cache-bytes", std::to_string(static_cast<std::uint64_t>(mib) << 20)});
  ServerBenchSettings warm = s;
  warm.duration_s = std::max(1, s.duration_s / 2);
  render_on_lfserver(warm, *lfserver, dataset, dataset.name(), size, proto::ImageEncoding::kJpeg,
                     connections);
  const proto::Stats before = lfserver_stats(lfserver->port());
  std::vector<RenderMeasurement> runs;
  for (int repeat = 0; repeat < s.repeats; ++repeat) {
    runs.push_back(render_on_lfserver(s, *lfserver, dataset, dataset.name(), size,
                                      proto::ImageEncoding::kJpeg, connections));
  }
  const proto::Stats after = lfserver_stats(lfserver->port());
  const RenderMeasurement& r = median_run<RenderMeasurement>(
      runs, [](const RenderMeasurement& x) -> const Measurement& { return x.load; });
  const double hits = static_cast<double>(after.cache_hits - before.cache_hits);
  const double misses = static_cast<double>(after.cache_misses - before.cache_misses);
  const double frames = static_cast<double>(after.renders - before.renders);
  const double fps = r.load.requests_per_s();
  out.add_row({label, std::to_string(mib), std::to_string(threads), std::to_string(size),
               std::to_string(connections), fixed(fps, 0), fixed(fps / connections, 1),
               hits + misses > 0 ? fixed(hits / (hits + misses), 3) : std::string("whole"),
               fixed(frames > 0 ? (hits + misses) / frames : 0, 0), fixed(r.cache_us_p50, 0),
               fixed(static_cast<double>(lfserver->resident_bytes()) / 1e6, 0),
               fixed(static_cast<double>(lfserver->peak_resident_bytes()) / 1e6, 0)});
}

// The cache table: every cache size, on --lfserver and (in turn) --compare-lfserver.
void cache_table(const Run& run, const Dataset& dataset, Table& out) {
  const fs::path dir = run.s.out_dir / "server-run" / "cache";
  for (const int mib : run.s.cache_mib) {
    if (!run.s.compare_lfserver.empty())
      cache_case(run, dataset, run.s.compare_lfserver, "compared", mib, dir, out);
    cache_case(run, dataset, run.s.lfserver, "this", mib, dir, out);
  }
}

// Every table at every thread count, lfserver started (and its tiles checked) once for each.
void measure(const Run& run, const Dataset& dataset, const std::vector<StoredTile>& tiles,
             Tables& out) {
  const fs::path scratch = run.s.out_dir / "server-run";
  const fs::path root = scratch / "www";
  if (run.baseline) write_tile_files(tiles, root);
  for (const int threads : run.s.threads) {
    if (!run.wants("fetch") && !run.wants("render")) break;
    ServerBenchSettings s = run.s;
    s.client_threads = run.s.client_threads == 0 ? threads : run.s.client_threads;
    const auto lfserver =
        start_lfserver(s, scratch / ("lfserver-" + std::to_string(threads)), threads);
    verify_lfserver_tiles(lfserver->port(), tiles);
    std::unique_ptr<ServerUnderTest> compared;
    if (run.wants("fetch") && !s.compare_lfserver.empty()) {
      ServerBenchSettings other = s;
      other.lfserver = s.compare_lfserver;
      compared = start_lfserver(other, scratch / ("lfserver-compared-" + std::to_string(threads)),
                                threads);
      verify_lfserver_tiles(compared->port(), tiles);
    }
    const Servers at{s, threads, *lfserver, compared.get(), nullptr, {}, tiles, {}};
    if (run.wants("fetch")) fetch_table(run, at, scratch, root, out);
    if (run.wants("render")) render_table(at, dataset, out.renders);
  }
  if (run.wants("fronts")) fronts_table(run, dataset, tiles, out.fronts);
  if (run.wants("cache")) cache_table(run, dataset, out.cache);
  if (run.wants("transports")) transports_table(run, dataset, tiles, out.transports);
}

// ---- Reporting -------------------------------------------------------------------------------

// The tables asked for, printed, added to the report and written as CSV; then the report.
void write_tables(const Run& run, const Tables& tables, std::ostringstream& report) {
  const fs::path& dir = run.s.out_dir;
  const auto emit = [&](const Table& table, const std::string& file) {
    std::ostringstream text;
    table.print(text);
    std::cout << text.str() << std::flush;
    report << text.str();
    table.write_csv(dir / file);
    spdlog::info("wrote {}", (dir / file).string());
  };
  if (run.wants("fetch")) {
    emit(tables.fetch, "server-fetch.csv");
    if (run.baseline) emit(tables.ratio, "server-fetch-ratio.csv");
    if (!run.s.strace.empty()) emit(tables.syscalls, "server-syscalls.csv");
  }
  if (run.wants("render")) emit(tables.renders, "server-render.csv");
  if (run.wants("fronts")) emit(tables.fronts, "server-fronts.csv");
  if (run.wants("cache")) emit(tables.cache, "server-cache.csv");
  if (run.wants("transports")) emit(tables.transports, "server-transports.csv");
  const std::string tail = "\nload average " + describe_machine().load_average + " at the end\n";
  report << tail;
  std::cout << tail;
  write_file_atomic(dir / "server-report.txt", report.str());
  spdlog::info("wrote {}", (dir / "server-report.txt").string());
}

}  // namespace

int server(int argc, const char* const* argv) {
  return cli::run("lfbench server", [&] {
    const po::options_description options = server_options();
    po::variables_map vm;
    if (!cli::parse(argc, argv, options, vm)) return 0;
    cli::setup_logging(vm);
    Run run = read_run(vm, argc, argv);
    fs::create_directories(run.s.out_dir);
    const Dataset dataset = open_dataset(vm, run.s);
    run.s.dataset = fs::absolute(dataset.path());
    const std::vector<StoredTile> tiles = stored_tiles(dataset, dataset.name());
    std::ostringstream report;
    report << circumstances(run, dataset, tiles);
    std::cout << report.str() << std::flush;
    Tables tables;
    measure(run, dataset, tiles, tables);
    write_tables(run, tables, report);
    return 0;
  });
}

}  // namespace lf::lfbench
