// lfbench render --quick as a user runs it: every table written, with the columns and rows the
// documentation describes. Timings are not checked: this is a smoke test, not a measurement.
#include <cstdio>
#include <sstream>

#include "codec/image_file.h"
#include "common/file_io.h"
#include "render/simd.h"
#include "testing/testing.h"

namespace lf {
namespace {

namespace fs = std::filesystem;

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

// A CSV as lfbench writes it (no quoted cells in these tables).
Csv read_csv(const fs::path& path) {
  Csv csv;
  std::istringstream in(read_text_file(path));
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    std::vector<std::string> cells(1);
    for (const char ch : line) {
      if (ch == ',') {
        cells.emplace_back();
      } else {
        cells.back() += ch;
      }
    }
    if (first) {
      csv.header = cells;
      first = false;
    } else {
      csv.rows.push_back(cells);
    }
  }
  return csv;
}

// The CSV at `path`, checked to have `columns` and `rows` rows of as many cells.
Csv check_csv(const fs::path& path, const std::vector<std::string>& columns, std::size_t rows) {
  CAPTURE(path);
  const Csv csv = read_csv(path);
  CHECK(csv.header == columns);
  CHECK(csv.rows.size() == rows);
  for (const auto& row : csv.rows) CHECK(row.size() == columns.size());
  return csv;
}

TEST_CASE("lfbench render --quick writes every table with its documented columns and rows") {
  testing::TempDir dir;
  // A 3 x 3 "real" capture of 16 x 16 JPEGs with recorded positions, and its import settings.
  fs::create_directories(dir / "real");
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      char name[64];
      std::snprintf(name, sizeof name, "cam_%d_%d_%.2f_%.2f.jpg", r, c, 5.0 * r + 0.1 * c,
                    5.0 * c - 0.1 * r);
      write_image_file(dir / "real" / name,
                       testing::smooth_image(16, 16, static_cast<std::uint64_t>(3 * r + c)), 90);
    }
  }
  write_file_atomic(dir / "real.json",
                    std::string(R"({"pattern": "cam_{row}_{col}_{y}_{x}.jpg", "rows_go": "up"})"));
  const auto run = testing::run_command(
      testing::program("lfbench") + " render --quick --quiet --log-level warn --out '" +
      (dir / "out").string() + "' --real-data '" + (dir / "real").string() + "' --real-config '" +
      (dir / "real.json").string() + "'");
  REQUIRE_MESSAGE(run.exit_code == 0, run.output);
  CHECK(run.output.find("memcpy, one core") != std::string::npos);

  const auto check = [&](const std::string& file, const std::vector<std::string>& columns,
                         std::size_t rows) { return check_csv(dir / "out" / file, columns, rows); };
  // Five schemes at the two quick sizes, scheme by scheme.
  const Csv runtime = check("runtime.csv",
                            {"scheme",
                             "size",
                             "views",
                             "frames",
                             "ms_median",
                             "ms_p95",
                             "mpixel_per_s",
                             "psnr_db",
                             "max_error",
                             "samples_per_pixel",
                             "mb_per_frame",
                             "effective_gb_per_s",
                             "memcpy_gb_per_s",
                             "fraction_of_memcpy",
                             "reference_ms_median",
                             "speedup_vs_reference",
                             "reference_psnr_db",
                             "footprint_ms",
                             "footprint_per_render",
                             "walk_ms",
                             "walk_per_render",
                             "pareto",
                             "simd"},
                            10);
  // Scheme by scheme, each through the sizes.
  CHECK(runtime.rows[0][0] == "nearest");
  CHECK(runtime.rows[1][0] == "nearest");
  CHECK(runtime.rows[1][1] == "32");
  CHECK(runtime.rows[2][0] == "uv-bilinear");
  // By default at this processor's best level only.
  for (const auto& row : runtime.rows) CHECK(row.back() == to_string(best_simd_level()));
  // The depth-corrected scheme last, without a footprint.
  CHECK(runtime.rows[8][0] == "depth-corrected");
  CHECK(runtime.rows[8][17].empty());
  CHECK(std::stod(runtime.rows[8][7]) > 0);
  // The Pareto front of ms against PSNR, per size: at least one row each, and no row on it beaten
  // by another of its size.
  for (const char* size : {"16", "32"}) {
    CAPTURE(size);
    int on_front = 0;
    for (const auto& row : runtime.rows) {
      if (row[1] != size || row[21] != "yes") continue;
      ++on_front;
      for (const auto& other : runtime.rows) {
        if (other[1] != size || &other == &row) continue;
        const double ms = std::stod(row[4]), other_ms = std::stod(other[4]);
        const double psnr = std::stod(row[7]), other_psnr = std::stod(other[7]);
        CHECK_FALSE((other_ms <= ms && other_psnr >= psnr && (other_ms < ms || other_psnr > psnr)));
      }
    }
    CHECK(on_front >= 1);
  }
  // The same schemes and sizes on three focal planes.
  const Csv focus = check(
      "focus.csv",
      {"scheme", "size", "frames", "plane_ms", "plane_psnr_db", "refocused_ms",
       "refocused_per_plane", "refocused_psnr_db", "auto_focus_ms", "auto_ms", "auto_per_plane",
       "auto_disparity_mean", "auto_psnr_db", "plane_footprint_ms", "refocused_footprint_ms"},
      8);
  CHECK(focus.rows[0][0] == "nearest");
  CHECK(std::stod(focus.rows[0][3]) > 0);
  check("real_fit.csv",
        {"views", "cameras", "spacing_u", "spacing_v", "angle_degrees", "rms_residual",
         "max_residual", "rms_residual_spacings", "max_residual_spacings", "worst_file"},
        1);
  // Four schemes, at the fitted grid positions and at the recorded ones, each on the capture's
  // plane, the best single plane and auto-focused; then the depth-corrected scheme at both
  // positions through depth estimated from the kept views.
  const Csv real = check(
      "real.csv",
      {"scheme", "positions", "focus", "disparity_mean", "views", "clamped", "psnr_mean_db",
       "psnr_min_db", "psnr_max_db", "mean_abs_error", "max_error", "ms_median", "focus_ms_median"},
      26);
  CHECK(real.rows[24][0] == "depth-corrected");
  CHECK(real.rows[24][2] == "estimated depth");
  CHECK(real.rows[0][4] == "5");  // of 3 x 3 views, the four corners are kept
  CHECK(real.rows[0][2] == "plane");
  CHECK(real.rows[0][3] == "0.000");
  CHECK(real.rows[2][2] == "auto");
  CHECK_FALSE(real.rows[2][12].empty());
  // Two sources, two subsamplings, two qualities.
  check("jpeg.csv",
        {"source", "quality", "subsampling", "images", "bytes_per_image", "bits_per_pixel",
         "encode_ms", "decode_ms", "image_psnr_db", "view_psnr_db", "view_psnr_lost_db"},
        8);
  check("complexity.csv",
        {"primitives", "scene_build_ms", "ray_traced_ms", "light_field_ms",
         "ray_traced_over_light_field", "psnr_db"},
        3);
  CHECK(fs::exists(dir / "out" / "report.txt"));
  CHECK(fs::exists(dir / "out" / "runtime.gp"));
  if (testing::run_command("command -v gnuplot").exit_code == 0)
    CHECK(fs::exists(dir / "out" / "runtime.png"));

  // The headline: table 1 for the default scheme only, reusing the cached datasets.
  const auto headline = testing::run_command(testing::program("lfbench") +
                                             " render --quick --headline --quiet "
                                             "--log-level warn --out '" +
                                             (dir / "out").string() + "'");
  REQUIRE_MESSAGE(headline.exit_code == 0, headline.output);
  CHECK(check("runtime.csv", runtime.header, 2).rows[1][0] == "uv-bilinear");

  // Remote JPEG frames: RGB8, then YCbCr planes with each DCT, at each of the two quick sizes; the
  // same JPEG from RGB8 and planes (quick sizes are whole 16 px blocks), so the same PSNR.
  const auto frames = testing::run_command(testing::program("lfbench") +
                                           " render --quick --tables frames --quiet "
                                           "--log-level warn --out '" +
                                           (dir / "out").string() + "'");
  REQUIRE_MESSAGE(frames.exit_code == 0, frames.output);
  const Csv frame_rows = check(
      "frames.csv",
      {"size", "input", "dct", "frames", "render_ms_median", "encode_ms_median", "total_ms_median",
       "frames_per_s", "entropy_ms_median", "jpeg_kb_mean", "psnr_db_vs_raw", "simd"},
      6);
  CHECK(frame_rows.rows[0][1] == "rgb");
  CHECK(frame_rows.rows[1][1] == "ycc");
  CHECK(frame_rows.rows[2][2] == "fast");
  CHECK(frame_rows.rows[0][10] == frame_rows.rows[1][10]);

  // Depth estimated from the images against the exact depth: the default dataset and the dense
  // one, one variant each when quick; errors are fractions and means of a finite sample.
  const auto depth = testing::run_command(testing::program("lfbench") +
                                          " render --quick --tables depth --quiet "
                                          "--log-level warn --out '" +
                                          (dir / "out").string() + "'");
  REQUIRE_MESSAGE(depth.exit_code == 0, depth.output);
  const Csv depth_rows =
      check("depth.csv",
            {"dataset", "cameras", "image", "variant", "planes", "disparities", "threads",
             "estimate_s", "ms_per_camera", "mean_abs_px", "rms_px", "badpix", "near_edge_share",
             "near_mean_abs_px", "near_badpix", "away_mean_abs_px", "away_badpix"},
            2);
  CHECK(depth_rows.rows[0][0] == "quick");
  CHECK(depth_rows.rows[1][0] == "quick-dense");
  for (const auto& row : depth_rows.rows) {
    CHECK(row[3] == "default");
    CHECK(std::stod(row[11]) >= 0);
    CHECK(std::stod(row[11]) <= 1);
  }

  // Every level forced in turn: rows level by level through the sizes, levels this processor
  // lacks skipped with a note.
  const auto levels = testing::run_command(testing::program("lfbench") +
                                           " render --quick --headline --quiet "
                                           "--log-level warn --simd avx512,portable,avx2 --out '" +
                                           (dir / "out").string() + "'");
  REQUIRE_MESSAGE(levels.exit_code == 0, levels.output);
  std::vector<std::string> expected;
  for (const SimdLevel level : kAllSimdLevels) {
    if (level <= best_simd_level()) {
      expected.insert(expected.end(), 2, to_string(level));
    } else {
      CHECK(levels.output.find(to_string(level) + ": skipped, this processor lacks it") !=
            std::string::npos);
    }
  }
  const Csv by_level = check("runtime.csv", runtime.header, expected.size());
  for (std::size_t i = 0; i < by_level.rows.size(); ++i) {
    CAPTURE(i);
    CHECK(by_level.rows[i].back() == expected[i]);
    CHECK(by_level.rows[i][1] == (i % 2 == 0 ? "16" : "32"));
    // Identical pixels at every level: the same error to the ground truth.
    CHECK(by_level.rows[i][7] == by_level.rows[i % 2][7]);
  }
}

TEST_CASE("lfbench server --quick writes its tables with their documented columns and rows") {
  testing::TempDir dir;
  // Without nginx or wrk the baseline is skipped, not failed: then only lfserver's rows exist.
  const bool baseline =
      testing::run_command("command -v nginx || test -x /usr/sbin/nginx").exit_code == 0 &&
      testing::run_command("command -v wrk").exit_code == 0;
  if (!baseline) MESSAGE("nginx or wrk is not installed: the nginx rows are not checked");
  const auto run = testing::run_command(testing::program("lfbench") +
                                        " server --quick --quiet --log-level warn --out '" +
                                        (dir / "out").string() + "'");
  REQUIRE_MESSAGE(run.exit_code == 0, run.output);
  CHECK(run.output.find(baseline ? "baseline: /" : "baseline: skipped") != std::string::npos);
  const std::vector<std::string> load = {"runs",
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
  const auto with = [&](std::vector<std::string> first, const std::vector<std::string>& then) {
    first.insert(first.end(), then.begin(), then.end());
    return first;
  };
  const auto check = [&](const std::string& file, const std::vector<std::string>& columns,
                         std::size_t rows) { return check_csv(dir / "out" / file, columns, rows); };
  // Quick: one thread, two connections, windows 1 and 4; in each nginx after lfserver, then the
  // floor servers (epoll, and io_uring where lfbench has liburing).
  const auto floor_help =
      testing::run_command(testing::program("lfbench") + " floor-server --help");
  REQUIRE(floor_help.exit_code == 0);
  const bool uring = floor_help.output.find("not in this build") == std::string::npos;
  const std::size_t per_case = 1 + (baseline ? 1 : 0) + (uring ? 2 : 1);
  const Csv fetch =
      check("server-fetch.csv",
            with({"server", "threads", "connections", "window", "client", "client_threads"}, load),
            2 * per_case);
  std::vector<std::string> servers;
  for (std::size_t i = 0; i < per_case; ++i) servers.push_back(fetch.rows[i][0]);
  std::vector<std::string> expected{"lfserver"};
  if (baseline) expected.push_back("nginx");
  expected.push_back("floor-epoll");
  if (uring) expected.push_back("floor-io_uring");
  CHECK(servers == expected);
  CHECK(fetch.rows[0][3] == "1");
  CHECK(fetch.rows[per_case][3] == "4");
  for (const auto& row : fetch.rows) CHECK(std::stod(row[9]) > 0);  // requests per second
  if (baseline) {
    const Csv ratio = check(
        "server-fetch-ratio.csv",
        {"threads", "connections", "window", "lfserver_requests_per_s", "nginx_requests_per_s",
         "ratio", "lfserver_cpu_us_per_request", "nginx_cpu_us_per_request", "cpu_ratio",
         "floor_requests_per_s", "lfserver_of_floor", "nginx_of_floor", "floor_cpu_us_per_request",
         "floor_io_uring_requests_per_s", "floor_io_uring_cpu_us_per_request"},
        2);
    for (const auto& row : ratio.rows) {
      CHECK(std::stod(row[9]) > 0);
      CHECK(row[13].empty() != uring);
    }
  } else {
    CHECK_FALSE(fs::exists(dir / "out" / "server-fetch-ratio.csv"));
  }
  // One size, raw and JPEG, one connection count.
  const Csv render = check("server-render.csv",
                           with({"threads", "size", "encoding", "connections", "client_threads"},
                                with(load, {"renders_per_s_per_thread", "renders_per_server_cpu_s",
                                            "queued_us_p50", "cache_us_p50", "render_us_p50",
                                            "encode_us_p50", "frame_kb_mean", "jpeg_psnr_db"})),
                           2);
  CHECK(render.rows[0][2] == "raw");
  CHECK(render.rows[0].back().empty());  // no PSNR for raw frames
  CHECK(render.rows[1][2] == "jpeg-q90");
  CHECK(std::stod(render.rows[1].back()) > 20);  // the JPEG frames against the raw ones
  CHECK(fs::exists(dir / "out" / "server-report.txt"));
}

TEST_CASE("lfbench server --tables cache: a row per cache size and build, with hit rate and RSS") {
  testing::TempDir dir;
  // Quick: 1 and 64 MiB; the same lfserver as the compared build, each size on both in turn.
  const auto run = testing::run_command(testing::program("lfbench") +
                                        " server --quick --quiet --log-level warn --tables cache" +
                                        " --compare-lfserver '" + testing::program("lfserver") +
                                        "' --out '" + (dir / "out").string() + "'");
  REQUIRE_MESSAGE(run.exit_code == 0, run.output);
  const Csv cache = check_csv(dir / "out" / "server-cache.csv",
                              {"lfserver", "cache_mib", "threads", "size", "connections",
                               "frames_per_s", "frames_per_s_per_client", "hit_rate",
                               "tile_lookups_per_frame", "cache_us_p50", "rss_mb", "peak_rss_mb"},
                              4);
  CHECK(cache.rows[0][0] == "compared");
  CHECK(cache.rows[1][0] == "this");
  CHECK(cache.rows[0][1] == "1");
  CHECK(cache.rows[3][1] == "64");
  for (const auto& row : cache.rows) {
    CHECK(std::stod(row[5]) > 0);   // frames per second
    CHECK(std::stod(row[10]) > 0);  // RSS
  }
  CHECK_FALSE(fs::exists(dir / "out" / "server-fetch.csv"));
}

TEST_CASE("lfbench server --tables transports: the client library over the protocol and HTTP") {
  testing::TempDir dir;
  const bool nginx =
      testing::run_command("command -v nginx || test -x /usr/sbin/nginx").exit_code == 0;
  if (!nginx) MESSAGE("nginx is not installed: the cache's rows are not checked");
  const auto run = testing::run_command(
      testing::program("lfbench") + " server --quick --quiet --log-level warn --tables transports" +
      " --out '" + (dir / "out").string() + "'");
  REQUIRE_MESSAGE(run.exit_code == 0, run.output);
  std::vector<std::string> columns = {"transport",
                                      "path",
                                      "threads",
                                      "sources",
                                      "window",
                                      "runs",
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
                                      "client_cores_busy",
                                      "cpu_us_per_request",
                                      "rate_vs_protocol",
                                      "cpu_vs_protocol"};
  // Quick: 2 sources, windows 1 and 4; the protocol, HTTP direct and (with nginx) the cache.
  const std::size_t paths = nginx ? 3 : 2;
  const Csv t = check_csv(dir / "out" / "server-transports.csv", columns, 2 * paths);
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    CAPTURE(i);
    CHECK(t.rows[i][0] ==
          std::vector<std::string>{"protocol", "HTTP", "HTTP (nginx cache)"}[i % paths]);
    CHECK(t.rows[i][3] == "2");
    CHECK(t.rows[i][4] == (i < paths ? "1" : "4"));
    CHECK(std::stod(t.rows[i][8]) > 0);   // requests per second
    CHECK(std::stod(t.rows[i][22]) > 0);  // CPU per request
    if (i % paths == 0) CHECK(t.rows[i][23] == "1.00");
  }
  CHECK_FALSE(fs::exists(dir / "out" / "server-fetch.csv"));
}

TEST_CASE("lfbench refuses bad usage") {
  const std::string lfbench = testing::program("lfbench");
  auto r = testing::run_command(lfbench + " render --tables runtime,bogus");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("unknown table 'bogus'") != std::string::npos);
  r = testing::run_command(lfbench + " render --views 12");
  CHECK(r.exit_code == 2);
  r = testing::run_command(lfbench + " frobnicate");
  CHECK(r.exit_code == 2);
  r = testing::run_command(lfbench + " render --simd avx3");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("unknown instruction set level 'avx3'") != std::string::npos);
  CHECK(testing::run_command(lfbench + " render --help").exit_code == 0);
  r = testing::run_command(lfbench + " server --tables fetch,bogus");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("unknown table 'bogus'") != std::string::npos);
  CHECK(testing::run_command(lfbench + " server --threads 0").exit_code == 2);
  CHECK(testing::run_command(lfbench + " server --duration 0").exit_code == 2);
  CHECK(testing::run_command(lfbench + " server --help").exit_code == 0);
  r = testing::run_command(lfbench + " floor-server --io select --port-file /dev/null");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("--io must be epoll or io_uring, not 'select'") != std::string::npos);
  CHECK(testing::run_command(lfbench + " floor-server").exit_code == 2);  // no --port-file
}

}  // namespace
}  // namespace lf
