// lfloadgen as a user runs it: the CSV it writes, the summary against the rows, open-loop
// arrival rates, bounded runs, failures counted rather than hung on.
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "codec/image_file.h"
#include "common/file_io.h"
#include "common/histogram.h"
#include "common/process.h"
#include "dataset/dataset.h"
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
  explicit Fixture(std::vector<std::string> extra = {}) {
    testing::write_test_datasets(dir.path());
    std::vector<std::string> args = {"--dataset", (dir / "tiled").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    server = std::make_unique<testing::ServerProcess>(dir.path(), args);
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
                                             "reconnects",  "status",
                                             "error"};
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

TEST_CASE(
    "--mode room: rooms of members who see each controller's move once, in order, or "
    "spoiled") {
  Fixture f;
  // 7 clients in rooms of 3: two full rooms and one of 1; two controllers per room (one in the
  // last), 12 moves each.
  const auto run = testing::run_command(
      f.loadgen("--mode room --clients 7 --room-size 3 --controllers 2 --frames 12 --path orbit "
                "--size 40x30 --encoding jpeg"));
  REQUIRE_MESSAGE(run.exit_code == 0, run.output);
  CHECK(run.output.find("rooms of 3 members") != std::string::npos);
  const auto rows = read_csv(f.dir / "out" / "frames.csv");
  // Per room, the moves (sequence numbers) its members were due; per member, what it got.
  std::map<int, std::set<int>> room_moves;
  std::map<int, std::vector<int>> shown;
  int spoiled = 0;
  for (const Row& r : rows) {
    CHECK(r.at("mode") == "room");
    const int client = std::stoi(r.at("client"));
    const int sequence = std::stoi(r.at("frame"));
    room_moves[client / 3].insert(sequence);
    if (r.at("status") == "spoiled") {
      ++spoiled;
      continue;
    }
    REQUIRE(r.at("status") == "ok");
    shown[client].push_back(sequence);
    CHECK(num(r, "bytes") > 40);  // a view and its JPEG frame
    CHECK(num(r, "total_ms") >= 0);
  }
  REQUIRE(room_moves.size() == 3);
  CHECK(room_moves[0].size() == 24);
  CHECK(room_moves[1].size() == 24);
  CHECK(room_moves[2].size() == 12);
  for (auto& [client, sequences] : shown) {
    CAPTURE(client);
    CHECK(std::is_sorted(sequences.begin(), sequences.end()));
    CHECK(std::adjacent_find(sequences.begin(), sequences.end()) == sequences.end());
    CHECK(room_moves[client / 3].count(sequences.back()) == 1);
    // The last move of its room always reaches a member: nothing newer can replace it.
    CHECK(sequences.back() == *room_moves[client / 3].rbegin());
  }
  CHECK(rows.size() == 2 * 3 * 24 + 12);
  const auto summary = read_csv(f.dir / "out" / "summary.csv");
  REQUIRE(summary.size() == 1);
  CHECK(summary[0].at("mode") == "room");
  CHECK(num(summary[0], "room_size") == 3);
  CHECK(num(summary[0], "room_moves") == 24 + 24 + 12);
  CHECK(num(summary[0], "spoiled") == spoiled);
  CHECK(num(summary[0], "frames") == static_cast<double>(rows.size()) - spoiled);
  // The server renders each room's view once (members share the format), the first views
  // included, a view moved on from before its render started not at all.
  CHECK(num(summary[0], "server_renders") <= 24 + 24 + 12 + 3);
  CHECK(num(summary[0], "server_renders") >= 3);

  const auto misfit = testing::run_command(f.loadgen("--mode room --clients 2 --controllers 3"));
  CHECK(misfit.exit_code == 2);
  CHECK(misfit.output.find("--controllers 3 do not fit rooms of 2 members") != std::string::npos);
}

TEST_CASE("--focus: every model renders every frame on the plane asked for, the same pixels") {
  Fixture f;
  const auto frames_of = [&](const std::string& focus, const std::string& out) {
    const auto run = testing::run_command(
        testing::program("lfloadgen") + " --quiet --server 127.0.0.1:" +
        std::to_string(f.server->port()) + " --out " + (f.dir / out).string() +
        " --mode all --clients 1 --frames 3 --save-frames 3 --size 40x30 --focus " + focus);
    REQUIRE_MESSAGE(run.exit_code == 0, run.output);
    CHECK(run.output.find("focus " + focus) != std::string::npos);
    std::map<std::string, Image> frames;
    for (const char* mode : {"local", "remote", "ondemand"}) {
      for (int k = 0; k < 3; ++k) {
        const std::string name = std::string(mode) + "_client0_frame" + std::to_string(k) + ".png";
        frames[name] = read_image_file(f.dir / out / "frames" / name);
      }
    }
    return frames;
  };
  auto plane = frames_of("plane", "plane");
  auto refocused = frames_of("disparity=1.5", "refocused");
  int differing = 0;
  for (int k = 0; k < 3; ++k) {
    const std::string frame = "_client0_frame" + std::to_string(k) + ".png";
    CAPTURE(frame);
    CHECK(refocused["remote" + frame].pixels == refocused["local" + frame].pixels);
    CHECK(refocused["ondemand" + frame].pixels == refocused["local" + frame].pixels);
    differing += refocused["local" + frame].pixels != plane["local" + frame].pixels ? 1 : 0;
  }
  CHECK(differing == 3);
  // The test datasets recommend no plane: each client says so; auto needs the images.
  const auto recommended =
      testing::run_command(f.loadgen("--mode remote --clients 1 --frames 1 --focus recommended"));
  CHECK(recommended.exit_code != 0);
  const auto rows = read_csv(f.dir / "out" / "frames.csv");
  REQUIRE_FALSE(rows.empty());
  CHECK(rows[0].at("error").find("recommends no focal depth") != std::string::npos);
  const auto automatic = testing::run_command(f.loadgen("--mode remote --focus auto"));
  CHECK(automatic.exit_code == 2);
  CHECK(automatic.output.find("--focus auto") != std::string::npos);
  // The depth-corrected scheme needs the depth maps, which local clients do not download, room
  // members that want the views alone do not render from, and the HTTP listener does not serve.
  const auto corrected = testing::run_command(f.loadgen("--mode local --scheme depth-corrected"));
  CHECK(corrected.exit_code == 2);
  CHECK(corrected.output.find("--scheme depth-corrected needs the depth maps") !=
        std::string::npos);
  CHECK(corrected.output.find("local clients render themselves") != std::string::npos);
  const auto views = testing::run_command(
      f.loadgen("--mode room --room-views --clients 2 --scheme depth-corrected"));
  CHECK(views.exit_code == 2);
  CHECK(views.output.find("--room-views members render themselves") != std::string::npos);
  const auto http = testing::run_command(
      f.loadgen("--mode ondemand --scheme depth-corrected --http-tiles 127.0.0.1:1"));
  CHECK(http.exit_code == 2);
  CHECK(http.output.find("which --http-tiles does not serve") != std::string::npos);
}

TEST_CASE("depth-corrected runs: on-demand clients fetch the maps, remote ones leave them") {
  testing::TempDir depth;
  testing::write_depth_dataset(depth / "depth");
  Fixture f({"--dataset", (depth / "depth").string()});
  for (const char* mode : {"ondemand", "remote"}) {
    CAPTURE(mode);
    const auto run = testing::run_command(f.loadgen(std::string("--mode ") + mode +
                                                    " --dataset depth --clients 2 --frames 6"
                                                    " --size 40x30 --scheme depth-corrected"));
    REQUIRE_MESSAGE(run.exit_code == 0, run.output);
    const auto rows = read_csv(f.dir / "out" / "frames.csv");
    REQUIRE(rows.size() == 12);
    for (const auto& row : rows) {
      CHECK(row.at("status") == "ok");
      CHECK(row.at("scheme") == "depth-corrected");
    }
  }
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

// Sanitizers' shadow memory and quarantine make a process's peak RSS mean nothing.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

// Runs a program with its output discarded; returns its peak resident set size in KiB (wait4's
// ru_maxrss), and its exit code in `exit_code`.
long peak_rss_kb(const std::vector<std::string>& args, int& exit_code) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  REQUIRE(::posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) == 0);
  posix_spawn_file_actions_destroy(&actions);
  int status = 0;
  rusage usage{};
  REQUIRE(::wait4(pid, &status, 0, &usage) == pid);
  exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return usage.ru_maxrss;
}

std::vector<std::string> loadgen_argv(std::uint16_t port, const fs::path& out,
                                      const std::string& args) {
  std::vector<std::string> argv = {testing::program("lfloadgen"),       "--quiet", "--server",
                                   "127.0.0.1:" + std::to_string(port), "--out",   out.string()};
  std::istringstream words(args);
  for (std::string w; words >> w;) argv.push_back(w);
  return argv;
}

TEST_CASE("finished local clients yield: a download sharing their thread finishes meanwhile") {
  Fixture f;
  const auto run = testing::run_command(
      f.loadgen("--mode local --clients 2 --threads 1 --frames 5000 --path orbit --size 16x12 "
                "--save-frames 0"));
  REQUIRE_MESSAGE(run.exit_code == 0, run.output);
  std::map<int, double> download_end, last_frame_start;
  for (const Row& r : read_csv(f.dir / "out" / "frames.csv")) {
    const int client = std::stoi(r.at("client"));
    if (std::stoi(r.at("frame")) == -1) {
      download_end[client] = num(r, "start_ms") + num(r, "total_ms");
    } else {
      last_frame_start[client] = std::max(last_frame_start[client], num(r, "start_ms"));
    }
  }
  REQUIRE(download_end.size() == 2);
  const int first = download_end[0] <= download_end[1] ? 0 : 1;
  const int second = 1 - first;
  // The client that finished first rendered its frames one per turn of the thread, so the
  // other's download went on between them instead of waiting for all 5000.
  CHECK(download_end[second] < last_frame_start[first]);
}

TEST_CASE("local clients downloading together hold one decoded copy, not one each" *
          doctest::skip(kSanitized)) {
  testing::TempDir dir;
  {
    DatasetSpec spec;
    SlabGeometry& g = spec.geometry;
    g.cameras_u = g.cameras_v = 8;
    g.camera_spacing_u = g.camera_spacing_v = 0.5;
    g.focal_distance = 4;
    g.image_width = g.image_height = 256;
    g.pixel_pitch_s = g.pixel_pitch_t = 2.0 / 256;
    spec.encoding = Encoding::kJpeg;
    spec.jpeg_quality = 90;
    spec.tile_size = 64;
    DatasetWriter writer(dir / "big", spec, false);
    for (int c = 0; c < g.camera_count(); ++c)
      writer.add_image(c, testing::smooth_image(256, 256, static_cast<std::uint64_t>(c)));
    writer.commit();
  }
  testing::ServerProcess server(dir.path(), {"--dataset", (dir / "big").string()});
  const double decoded_kb = 64 * 256 * 256 * 3 / 1024.0;  // 12 MiB
  const auto peak = [&](int clients) {
    int code = -1;
    const long kb = peak_rss_kb(
        loadgen_argv(server.port(), dir / "out",
                     "--mode local --frames 2 --size 16 --save-frames 0 --threads 2 --clients " +
                         std::to_string(clients)),
        code);
    CHECK(code == 0);
    return static_cast<double>(kb);
  };
  const double one = peak(1), many = peak(20);
  MESSAGE("peak RSS: 1 local client " << one / 1024 << " MiB, 20 clients " << many / 1024
                                      << " MiB, a decoded copy " << decoded_kb / 1024 << " MiB");
  // 20 decoded copies would add 19 x 12 MiB; the compressed download is held once, the decoded
  // light field once, and each client a part's worth of scratch.
  CHECK(many - one < 4 * decoded_kb);
}

TEST_CASE("--mode all keeps what it measured when the server dies in a mode, and says so") {
  Fixture f;
  ChildProcess loadgen(loadgen_argv(f.server->port(), f.dir / "out",
                                    "--mode all --clients 2 --frames 100000000 --duration 3 "
                                    "--size 16 --save-frames 0 --timeout 2000"),
                       f.dir / "loadgen.log");
  std::this_thread::sleep_for(std::chrono::seconds(1));  // the local clients have downloaded
  f.server->stop(9);
  const int code = loadgen.wait();
  const std::string log = loadgen.log();
  CAPTURE(log);
  CHECK(code == 3);  // some clients failed for good
  CHECK(log.find("unavailable") != std::string::npos);
  std::map<std::string, int> ok, failed;
  std::map<std::string, std::set<int>> clients;
  for (const Row& r : read_csv(f.dir / "out" / "frames.csv")) {
    (r.at("status") == "ok" ? ok : failed)[r.at("mode")]++;
    clients[r.at("mode")].insert(std::stoi(r.at("client")));
    if (r.at("status") != "ok") CHECK(num(r, "total_ms") > 0);  // the time until it failed
  }
  CHECK(ok["local"] > 2);  // downloads and frames rendered with the server gone
  CHECK(ok["remote"] == 0);
  CHECK(ok["ondemand"] == 0);
  CHECK(failed["remote"] >= 2);  // every client of the modes the server missed has a row
  CHECK(failed["ondemand"] >= 2);
  CHECK(clients["remote"].size() == 2);
  CHECK(clients["ondemand"].size() == 2);
  const auto summary = read_csv(f.dir / "out" / "summary.csv");
  REQUIRE(summary.size() == 3);
  for (const Row& s : summary) CHECK(s.at("server_renders").empty());  // unavailable, not 0
}

TEST_CASE("a run whose every client failed exits non-zero, and failed rows say how long it took") {
  Fixture f;
  const auto run = testing::run_command(
      f.loadgen("--mode remote --clients 3 --frames 2 --dataset nosuch --save-frames 0"));
  CHECK_MESSAGE(run.exit_code == 3, run.output);
  const auto rows = read_csv(f.dir / "out" / "frames.csv");
  CHECK(rows.size() == 3);
  for (const Row& r : rows) {
    CHECK(r.at("status") == "error");
    CHECK(r.at("error").find("nosuch") != std::string::npos);
    CHECK(num(r, "total_ms") > 0);  // until the failure, not a made-up 0
  }
  const auto summary = read_csv(f.dir / "out" / "summary.csv");
  REQUIRE(summary.size() == 1);
  CHECK(num(summary[0], "failed_clients") == 3);
}

TEST_CASE(
    "--token-file: a signed token with the rights runs, one without render gets its frames "
    "refused") {
  testing::TempDir secret_dir;
  write_file_atomic(secret_dir / "secret", std::string_view("s3cret\n"));
  Fixture f({"--token-secret-file", (secret_dir / "secret").string()});
  const auto mint = [&](const std::string& rights, const std::string& file) {
    const auto minted = testing::run_command(
        "(" + testing::program("lfserver") + " token --secret-file " +
        (secret_dir / "secret").string() + " --subject loadgen --datasets tiled --rights " +
        rights + " --ttl 10m >" + (secret_dir / file).string() + ")");
    REQUIRE_MESSAGE(minted.exit_code == 0, minted.output);
  };
  mint("read,render", "good");
  mint("read", "reader");
  const auto good = testing::run_command(
      f.loadgen("--mode remote --clients 1 --frames 2 --save-frames 0 --token-file " +
                (secret_dir / "good").string()));
  CHECK_MESSAGE(good.exit_code == 0, good.output);
  const auto reader = testing::run_command(
      f.loadgen("--mode remote --clients 1 --frames 2 --save-frames 0 --token-file " +
                (secret_dir / "reader").string()));
  // Each frame fails, saying why; the connection stays up (FORBIDDEN is not fatal).
  const auto rows = read_csv(f.dir / "out" / "frames.csv");
  REQUIRE(rows.size() == 2);
  for (const Row& r : rows) {
    CHECK(r.at("status") == "error");
    CHECK(r.at("error").find("token for loadgen does not allow render") != std::string::npos);
  }
  CHECK_MESSAGE(reader.output.find("2 failed frames") != std::string::npos, reader.output);
  const auto both =
      testing::run_command(f.loadgen("--token x --token-file " + (secret_dir / "good").string()));
  CHECK(both.exit_code == 2);
  CHECK(both.output.find("give --token or --token-file, not both") != std::string::npos);
}

TEST_CASE("open loop: fps is a client's frames over its time in the run") {
  Fixture f;
  // 0.4 frames per second for 5 s: about 2 frames per client, some with 1, which a rate over
  // the span of a client's own frames would count as 1 / latency.
  const auto run = testing::run_command(
      f.loadgen("--mode remote --clients 6 --loop open --rate 0.4 --duration 5 --frames 100000 "
                "--path orbit --size 16 --save-frames 0"));
  REQUIRE_MESSAGE(run.exit_code == 0, run.output);
  int frames = 0;
  for (const Row& r : read_csv(f.dir / "out" / "frames.csv")) frames += r.at("status") == "ok";
  const auto summary = read_csv(f.dir / "out" / "summary.csv");
  REQUIRE(summary.size() == 1);
  CHECK(num(summary[0], "fps_mean") == doctest::Approx(frames / 6.0 / 5.0).epsilon(0.05));
  CHECK(num(summary[0], "fps_worst") <= num(summary[0], "fps_mean"));
}

TEST_CASE("a server restart mid-run: every model reconnects and the run completes") {
  Fixture f;
  const std::uint16_t port = f.server->port();
  const std::vector<std::string> modes = {"local", "remote", "ondemand"};
  std::vector<std::unique_ptr<ChildProcess>> runs;
  for (const std::string& mode : modes) {
    runs.push_back(std::make_unique<ChildProcess>(
        loadgen_argv(port, f.dir / ("out-" + mode),
                     "--mode " + mode +
                         " --clients 3 --frames 100000000 --duration 4 --size 24 --save-frames 0 "
                         "--reconnect-attempts 40 --reconnect-delay 50 --reconnect-max-delay 400"),
        f.dir / (mode + ".log")));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  f.server->stop(9);
  f.server = std::make_unique<testing::ServerProcess>(
      f.dir.path(), std::vector<std::string>{"--dataset", (f.dir / "tiled").string(), "--port",
                                             std::to_string(port)});
  for (std::size_t i = 0; i < modes.size(); ++i) {
    CAPTURE(modes[i]);
    const int code = runs[i]->wait();
    CHECK_MESSAGE(code == 0, runs[i]->log());
    const auto summary = read_csv(f.dir / ("out-" + modes[i]) / "summary.csv");
    REQUIRE(summary.size() == 1);
    CHECK(num(summary[0], "reconnects") >= 3);  // every client's connection came back
    CHECK(num(summary[0], "failed_clients") == 0);
    CHECK(num(summary[0], "frames") > 0);
    // Frames went on after the restart (the run lasted 4 s, the restart came at 1.5 s).
    double last_end = 0;
    for (const Row& r : read_csv(f.dir / ("out-" + modes[i]) / "frames.csv")) {
      if (r.at("status") == "ok")
        last_end = std::max(last_end, num(r, "start_ms") + num(r, "total_ms"));
    }
    CHECK(last_end > 2500);
  }
}

TEST_CASE("open loop: remote clients whose connection is lost for good fail the run") {
  Fixture f;
  ChildProcess loadgen(
      loadgen_argv(f.server->port(), f.dir / "out",
                   "--mode remote --clients 2 --loop open --rate 50 --duration 3 --frames 100000 "
                   "--size 16 --save-frames 0 --reconnect-attempts 0"),
      f.dir / "loadgen.log");
  std::this_thread::sleep_for(std::chrono::seconds(1));
  f.server->stop(9);
  CHECK_MESSAGE(loadgen.wait() == 3, loadgen.log());
  const auto summary = read_csv(f.dir / "out" / "summary.csv");
  REQUIRE(summary.size() == 1);
  CHECK(num(summary[0], "failed_clients") == 2);
  CHECK(summary[0].at("server_renders").empty());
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
