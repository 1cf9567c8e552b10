// lfloadgen as a user runs it: the CSV it writes, the summary against the rows, open-loop
// arrival rates, bounded runs, failures counted rather than hung on.
#include <cmath>
#include <map>
#include <sstream>

#include "common/file_io.h"
#include "common/histogram.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace fs = std::filesystem;

using Row = std::map<std::string, std::string>;

std::vector<Row> read_csv(const fs::path& file, std::vector<std::string>* header_out = nullptr) {
  std::istringstream in(read_text_file(file));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream h(line);
  for (std::string field; std::getline(h, field, ',');) header.push_back(field);
  if (header_out != nullptr) *header_out = header;
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    Row row;
    std::stringstream fields(line);
    std::size_t i = 0;
    for (std::string field; i < header.size() && std::getline(fields, field, ','); ++i)
      row[header[i]] = field;
    rows.push_back(row);
  }
  return rows;
}

double num(const Row& r, const std::string& key) {
  return std::stod(r.at(key));
}

struct Fixture {
  testing::TempDir dir;
  std::unique_ptr<testing::ServerProcess> server;
  Fixture() {
    testing::write_test_datasets(dir.path());
    server = std::make_unique<testing::ServerProcess>(
        dir.path(), std::vector<std::string>{"--dataset", (dir / "tiled").string()});
  }
  std::string loadgen(const std::string& args) const {
    return testing::program("lfloadgen") +
           " --quiet --server 127.0.0.1:" + std::to_string(server->port()) + " --out " +
           (dir / "out").string() + " " + args;
  }
};

TEST_CASE("lfloadgen writes one row per frame and a summary consistent with the rows") {
  Fixture f;
  const auto run = testing::run_command(
      f.loadgen("--mode all --clients 3 --frames 8 --path orbit --size 40x30"));
  REQUIRE_MESSAGE(run.exit_code == 0, run.output);
  CHECK(run.output.find("ondemand") != std::string::npos);
  std::vector<std::string> header;
  const auto rows = read_csv(f.dir / "out" / "frames.csv", &header);
  const std::vector<std::string> expected = {"clients",     "width",
                                             "height",      "scheme",
                                             "client",      "frame",
                                             "mode",        "vx",
                                             "vy",          "vz",
                                             "start_ms",    "render_ms",
                                             "transfer_ms", "queue_ms",
                                             "server_ms",   "total_ms",
                                             "bytes",       "images_fetched",
                                             "cache_hits",  "prefetch_hits",
                                             "status",      "error"};
  CHECK(header == expected);
  // 3 modes x 3 clients x 8 frames, plus one download row per local client.
  CHECK(rows.size() == 3 * 3 * 8 + 3);
  const auto summary = read_csv(f.dir / "out" / "summary.csv");
  REQUIRE(summary.size() == 3);
  for (const Row& s : summary) {
    const std::string mode = s.at("mode");
    CAPTURE(mode);
    LogHistogram latency;
    double total = 0;
    int frames = 0;
    for (const Row& r : rows) {
      if (r.at("mode") != mode || std::stoi(r.at("frame")) < 0) continue;
      CHECK(r.at("status") == "ok");
      ++frames;
      total += num(r, "total_ms");
      latency.record(static_cast<std::uint64_t>(num(r, "total_ms") * 1000 + 0.5));
      CHECK(num(r, "clients") == 3);
      CHECK(num(r, "width") == 40);
      CHECK(num(r, "height") == 30);
      if (mode == "local") CHECK(num(r, "bytes") == 0);
      if (mode == "remote") CHECK(num(r, "bytes") >= 40 * 30 * 3);
      // CPU time spent on the frame, and waiting, lie within its wall time.
      CHECK(num(r, "total_ms") + 0.01 >= num(r, "render_ms"));
      CHECK(num(r, "total_ms") + 0.01 >= num(r, "transfer_ms"));
    }
    CHECK(num(s, "frames") == frames);
    CHECK(num(s, "clients") == 3);
    CHECK(num(s, "errors") == 0);
    CHECK(num(s, "total_ms") == doctest::Approx(total / frames).epsilon(0.01));
    CHECK(num(s, "latency_p50_ms") ==
          doctest::Approx(static_cast<double>(latency.percentile(0.5)) / 1000).epsilon(0.01));
    CHECK(num(s, "latency_max_ms") ==
          doctest::Approx(static_cast<double>(latency.max()) / 1000).epsilon(0.01));
    CHECK(num(s, "fps_worst") <= num(s, "fps_mean") + 1e-6);
    if (mode == "ondemand") CHECK(num(s, "cache_hit_rate") > 0);
    if (mode == "remote") CHECK(num(s, "server_renders") == 24);
  }
  // A few frames were saved.
  CHECK(fs::exists(f.dir / "out" / "frames" / "remote_client0_frame0.png"));
}

TEST_CASE("open loop: frames are due at the requested Poisson rate") {
  Fixture f;
  const auto run =
      testing::run_command(f.loadgen("--mode remote --clients 2 --loop open --rate 40 --duration 3 "
                                     "--frames 100000 --path orbit --size 16 --save-frames 0"));
  REQUIRE_MESSAGE(run.exit_code == 0, run.output);
  const auto rows = read_csv(f.dir / "out" / "frames.csv");
  std::map<int, std::vector<double>> starts;
  for (const Row& r : rows) starts[std::stoi(r.at("client"))].push_back(num(r, "start_ms"));
  REQUIRE(starts.size() == 2);
  for (auto& [client, s] : starts) {
    std::sort(s.begin(), s.end());
    // 40 per second for 3 seconds: 120 expected, Poisson standard deviation about 11.
    CHECK(s.size() > 80);
    CHECK(s.size() < 160);
    const double mean_gap = (s.back() - s.front()) / static_cast<double>(s.size() - 1);
    CHECK(mean_gap == doctest::Approx(25.0).epsilon(0.3));
    CHECK(s.back() < 3000);  // nothing was started after the duration
  }
}

TEST_CASE("an absent server is a clear error, not a hang") {
  testing::TempDir dir;
  const auto run =
      testing::run_command(testing::program("lfloadgen") + " --quiet --server 127.0.0.1:1 --out " +
                           (dir / "out").string() + " --mode remote --timeout 2000");
  CHECK(run.exit_code == 1);
  CHECK(run.output.find("cannot reach the server") != std::string::npos);
  const auto bad = testing::run_command(testing::program("lfloadgen") + " --mode sideways");
  CHECK(bad.exit_code != 0);
  CHECK(bad.output.find("unknown mode") != std::string::npos);
}

TEST_CASE("lfloadgen path writes paths the loader reads back") {
  testing::TempDir dir;
  for (const char* kind : {"thesis", "orbit", "pan", "zoom", "random"}) {
    const auto run = testing::run_command(testing::program("lfloadgen") + " path --kind " + kind +
                                          " --points 30 --output " +
                                          (dir / (std::string(kind) + ".csv")).string());
    REQUIRE_MESSAGE(run.exit_code == 0, run.output);
  }
  const std::string text = read_text_file(dir / "thesis.csv");
  CHECK(text.find("-0.649806, -0.375056, 4") != std::string::npos);
}

}  // namespace
}  // namespace lf
