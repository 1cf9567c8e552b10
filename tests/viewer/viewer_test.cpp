// The browser viewer (web/) in a real headless Chromium, against a real lfserver: each model
// replays the thesis's path and its canvas is compared with lfrender's image of the same
// viewpoint, scheme and size; the HUD's counters add up; models and datasets switch mid-session;
// the server's WebSocket limits (oversized frames, tokens, origins) show as clear errors in the
// page; the page's protocol module writes docs/protocol.md's example frames; two pages share a
// room (one controls, the other follows and cannot move it; control passes on when one leaves).
//
// Environment: LF_VIEWER_FIGURES=1 writes the screenshots into docs/figures/viewer/ (otherwise
// into the test's temporary directory); LF_VIEWER_MEASURE=FILE runs the measurement case
// (frames per second, time to first frame, bytes per frame per model at 256 and 512 px) and
// writes its table to FILE (scripts/viewer-bench).
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "codec/image_file.h"
#include "codec/jpeg.h"
#include "common/file_io.h"
#include "common/image_metrics.h"
#include "dataset/dataset.h"
#include "render/footprint.h"
#include "render/geometry.h"
#include "testing/server_harness.h"
#include "testing/testing.h"
#include "webdriver.h"

namespace lf::testing {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// ---- Datasets ---------------------------------------------------------------------------------

// The synthetic datasets, generated once into the build tree (lfgen writes a dataset as a whole
// directory, and a concurrent test that finds one there uses it).
fs::path data_dir() {
  return fs::path(program("lfgen")).parent_path().parent_path() / "tests" / "viewer-data";
}

fs::path synth_dataset(const std::string& name, const std::string& options) {
  const fs::path dir = data_dir() / name;
  if (fs::exists(dir / "manifest.json")) return dir;
  fs::create_directories(data_dir());
  const fs::path scratch = data_dir() / (name + ".tmp-" + std::to_string(::getpid()));
  const CommandResult r =
      run_command(program("lfgen") + " synth -q --samples 1 --threads 2 --force --output " +
                  scratch.string() + " " + options);
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  std::error_code ec;
  fs::rename(scratch, dir, ec);
  if (ec) fs::remove_all(scratch, ec);  // another test made it meanwhile
  REQUIRE(fs::exists(dir / "manifest.json"));
  return dir;
}

// Everything the tests serve: two synthetic light fields (JPEG q90 4:2:0 in 64 px tiles; raw,
// non-square, in 32 px tiles that do not divide it, on a coloured background) and the harness's
// two (JPEG q95 4:4:4 in 16 px tiles; raw whole images of noise).
struct Datasets {
  fs::path synth_jpeg, synth_raw, tiled, raw;
  std::vector<std::string> server_args() const {
    std::vector<std::string> args;
    for (const fs::path& d : {synth_jpeg, synth_raw, tiled, raw})
      args.insert(args.end(), {"--dataset", d.string()});
    return args;
  }
  fs::path path(const std::string& name) const {
    if (name == "synth-jpeg") return synth_jpeg;
    if (name == "synth-raw") return synth_raw;
    if (name == "tiled") return tiled;
    return raw;
  }
};

Datasets make_datasets(const TempDir& tmp) {
  Datasets d;
  d.synth_jpeg = synth_dataset(
      "synth-jpeg",
      "--cameras 8x8 --size 128 --tile-size 64 --encoding jpeg --quality 90 --subsampling 420");
  d.synth_raw = synth_dataset(
      "synth-raw",
      "--cameras 8x6 --size 96x80 --tile-size 32 --encoding raw --background 30,60,90");
  write_test_datasets(tmp.path());
  d.tiled = tmp / "tiled";
  d.raw = tmp / "raw";
  return d;
}

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// ---- Pixels -----------------------------------------------------------------------------------

// lfrender's image of a thesis viewpoint.
Image lfrender(const TempDir& tmp, const fs::path& dataset, const json& view,
               const std::string& scheme, int width, int height) {
  static int counter = 0;
  const fs::path out = tmp / ("lfrender-" + std::to_string(counter++) + ".png");
  std::ostringstream cmd;
  cmd.precision(17);
  cmd << program("lfrender") << " --log-level off --dataset " << dataset.string() << " --view "
      << view["x"].get<double>() << "," << view["y"].get<double>() << "," << view["z"].get<double>()
      << " --scheme " << scheme << " --size " << width << "x" << height << " --output "
      << out.string();
  const CommandResult r = run_command(cmd.str());
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  return read_image_file(out);
}

Image canvas_image(const json& capture) {
  Image image(capture["width"].get<int>(), capture["height"].get<int>());
  const std::vector<std::uint8_t> rgb = decode_base64(capture["rgb_base64"].get<std::string>());
  REQUIRE(rgb.size() == image.pixels.size());
  image.pixels = rgb;
  return image;
}

struct Agreement {
  int pixels = 0;
  int within = 0;  // pixels whose every channel is within the tolerance
  int max_abs = 0;
  double fraction() const { return pixels ? static_cast<double>(within) / pixels : 0; }
};

Agreement agreement(const Image& a, const Image& b, int tolerance) {
  REQUIRE(a.width == b.width);
  REQUIRE(a.height == b.height);
  Agreement r;
  r.pixels = a.width * a.height;
  for (std::size_t i = 0; i < a.pixels.size(); i += 3) {
    int worst = 0;
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, std::abs(int{a.pixels[i + c]} - int{b.pixels[i + c]}));
    r.max_abs = std::max(r.max_abs, worst);
    if (worst <= tolerance) ++r.within;
  }
  return r;
}

// The bound every comparison asserts: within 2 per channel on at least 99.9% of pixels. Raw data
// and JPEG tiles (which Chromium decodes with the same libjpeg-turbo and settings as TurboJPEG)
// measure 0 everywhere here; the bound is the issue's, and leaves room for a GPU whose division
// is not correctly rounded (a coordinate one float step off moves a weight by 1/1024).
constexpr int kTolerance = 2;
constexpr double kFraction = 0.999;

// A remote JPEG frame's reference: lfrender's frame through the server's own encoder (TurboJPEG,
// the request's quality, 4:2:0) and TurboJPEG's decoder. What is left is the browser's decoding
// of the same JPEG bytes; the codec's own error (reference against the raw frame) is printed.
Image as_server_jpeg(const Image& frame, int quality) {
  const std::vector<std::uint8_t> jpeg = encode_jpeg(frame, quality, ChromaSubsampling::k420);
  return decode_jpeg(jpeg);
}

// ---- The page ---------------------------------------------------------------------------------

std::string page_url(std::uint16_t http_port, const std::string& query) {
  return "http://127.0.0.1:" + std::to_string(http_port) + "/" + (query.empty() ? "" : "?" + query);
}

// Opens the viewer and waits for it to be ready (connected, the first model set up and its first
// frame shown); returns "" or the error it failed with.
std::string open_viewer(Browser& browser, std::uint16_t http_port, const std::string& query) {
  browser.open(page_url(http_port, query));
  json value;
  return browser.run_error("return lf.ready.then(() => true)", &value);
}

json errors(Browser& browser) {
  return browser.run("return lf.errors");
}

void require_no_errors(Browser& browser) {
  const json e = errors(browser);
  CHECK_MESSAGE(e.empty(), "the page logged errors: " << e.dump());
}

std::vector<std::uint8_t> screenshot(Browser& browser, const TempDir& tmp,
                                     const std::string& name) {
  const std::vector<std::uint8_t> png = browser.screenshot_png();
  const char* figures = std::getenv("LF_VIEWER_FIGURES");
  const fs::path dir = figures != nullptr && std::string(figures) == "1"
                           ? source_dir() / "docs" / "figures" / "viewer"
                           : tmp.path();
  fs::create_directories(dir);
  write_file_atomic(dir / (name + ".png"), std::string(png.begin(), png.end()));
  return png;
}

const char* const kSchemes[] = {"nearest", "uv-bilinear", "st-bilinear", "quadrilinear"};

// The largest difference and the pixels that differ at all, over the captures since the last
// report: what docs/viewer.md states as measured.
struct Measured {
  int captures = 0, max_abs = 0;
  long differing = 0, pixels = 0;
};
Measured g_measured;

void report_measured(const std::string& what) {
  MESSAGE(what << ": " << g_measured.captures << " canvases against lfrender, "
               << g_measured.differing << " of " << g_measured.pixels
               << " pixels differ, by at most " << g_measured.max_abs);
  g_measured = {};
}

// Compares one canvas capture with lfrender's image of its viewpoint.
void check_capture(const TempDir& tmp, const fs::path& dataset, const json& capture,
                   const std::string& scheme, bool jpeg_frames, const std::string& what) {
  const Image canvas = canvas_image(capture);
  const Image rendered =
      lfrender(tmp, dataset, capture["view"], scheme, canvas.width, canvas.height);
  const Image reference = jpeg_frames ? as_server_jpeg(rendered, 90) : rendered;
  const Agreement a = agreement(canvas, reference, kTolerance);
  const Agreement exact = agreement(canvas, reference, 0);
  ++g_measured.captures;
  g_measured.max_abs = std::max(g_measured.max_abs, a.max_abs);
  g_measured.differing += exact.pixels - exact.within;
  g_measured.pixels += exact.pixels;
  INFO(what << " at view " << capture["view"].dump() << ": " << a.within << " of " << a.pixels
            << " pixels within " << kTolerance << ", max difference " << a.max_abs);
  CHECK(a.fraction() >= kFraction);
}

// The counters after a run add up: every byte received is control, setup, frames, waiting or
// discarded; frames as many as shown; on demand, hits and misses those of the cache.
void check_counters(const json& c, int frames, const std::string& model) {
  INFO("counters: " << c.dump());
  CHECK(c["frames"].get<int>() == frames);
  CHECK(c["frame_errors"].get<int>() == 0);
  const auto n = [&](const json& v) { return v.is_null() ? 0.0 : v.get<double>(); };
  const double setup = c["setup"].is_null() ? 0 : n(c["setup"]["bytes"]);
  CHECK(n(c["run_bytes"]) == n(c["control_bytes"]) + setup + n(c["totals"]["bytes"]) +
                                 n(c["waiting_bytes"]) + n(c["discarded_bytes"]));
  CHECK(n(c["run_bytes"]) > 0);
  if (model == "local") CHECK(n(c["totals"]["bytes"]) == 0);  // never contacts the server again
  if (model == "remote") CHECK(n(c["totals"]["bytes"]) > 0);
  if (model == "ondemand") {
    REQUIRE(c["cache"].is_object());
    CHECK(c["cache"]["hits"].get<int>() == c["totals"]["cache_hits"].get<int>());
    CHECK(c["cache"]["misses"].get<int>() == c["totals"]["fetched"].get<int>());
    CHECK(c["cache"]["prefetch_used"].get<int>() <= c["cache"]["prefetched"].get<int>());
  }
}

// ---- One model through the thesis path --------------------------------------------------------

struct ModelRun {
  std::string model;
  std::string dataset;
  std::string frames = "jpeg";  // remote frames
};

void replay_and_compare(Browser& browser, const TempDir& tmp, const Datasets& d,
                        std::uint16_t http_port, const ModelRun& run) {
  const int width = 128, height = 112;
  const bool jpeg_frames = run.model == "remote" && run.frames == "jpeg";
  const std::string what =
      run.model + " " + run.dataset + (run.model == "remote" ? " " + run.frames + " frames" : "");
  INFO(what);
  REQUIRE(open_viewer(browser, http_port,
                      "model=" + run.model + "&dataset=" + run.dataset +
                          "&size=" + std::to_string(width) + "x" + std::to_string(height) +
                          "&scheme=uv-bilinear&encoding=" + run.frames) == "");
  const json before = browser.run("return lf.server_stats()");
  const json replay = browser.run("return lf.replay('thesis', {capture: [1, 6, 10]})");
  REQUIRE(replay["points"].get<int>() == 11);
  for (const json& capture : replay["captures"])
    check_capture(tmp, d.path(run.dataset), capture, "uv-bilinear", jpeg_frames, what);
  const json c = browser.run("return lf.counters()");
  check_counters(c, 12, run.model);  // the first view, then the path's 11
  const std::string hud = browser.run("return lf.hud_text()").get<std::string>();
  CHECK(hud.find("12 frames") != std::string::npos);
  CHECK(hud.find(run.model) != std::string::npos);
  if (run.model == "remote") {
    // One RENDER per frame shown (the first view's was before `before`).
    const json after = browser.run("return lf.server_stats()");
    CHECK(after["renders"].get<int>() - before["renders"].get<int>() == 11);
  }

  // The other schemes at the path's last viewpoint.
  for (const char* scheme : kSchemes) {
    const json capture = browser.run(
        "const s = arguments[0]; return lf.configure({scheme: s}).then(() => lf.view({x: "
        "-0.920195, y: -0.357611, z: 4}))"
        ".then(() => ({...lf.read_pixels(), view: {x: -0.920195, y: -0.357611, z: 4}}))",
        json::array({std::find(std::begin(kSchemes), std::end(kSchemes), std::string(scheme)) -
                     std::begin(kSchemes)}));
    check_capture(tmp, d.path(run.dataset), capture, scheme, jpeg_frames, what + " " + scheme);
  }
  report_measured(what);
  require_no_errors(browser);
}

// The footprints the page computes are the C++ footprints.
void check_footprints(Browser& browser, const fs::path& dataset_dir) {
  const Dataset dataset = Dataset::open(dataset_dir);
  const SlabGeometry& g = dataset.geometry();
  for (const auto& [vx, vy, vz] : {std::tuple{0.0, 0.0, 4.0},
                                   {-0.920195, -0.357611, 4.0},
                                   {0.3, 0.7, 1.5},
                                   {0.95, -0.95, 0.2}}) {
    const json js =
        browser.run("return lf.footprint({x: arguments[0], y: arguments[1], z: arguments[2]})",
                    json::array({vx, vy, vz}));
    const json c = browser.run("return lf.counters()");
    const Viewer viewer = default_viewer(g, eye_from_thesis_viewpoint(g, vx, vy, vz),
                                         c["width"].get<int>(), c["height"].get<int>());
    const Footprint footprint = compute_footprint(
        g, viewer, static_cast<Scheme>(c["scheme"].get<int>()), dataset.tile_grid().tile_size());
    json expected = json::array();
    for (const TileId t : footprint.tiles()) expected.push_back({t.camera, t.tile});
    CAPTURE(vx);
    CAPTURE(vy);
    CAPTURE(vz);
    CHECK(js == expected);
  }
}

struct Stage {
  TempDir tmp;
  Datasets datasets = make_datasets(tmp);
  ServerProcess server{tmp.path(),
                       with(datasets.server_args(), {"--http-port", "0", "--threads", "1"})};
  Browser browser{tmp.path()};
};

TEST_CASE(
    "local: the thesis path in the browser gives lfrender's pixels, every dataset and scheme") {
  Stage s;
  for (const char* dataset : {"synth-raw", "synth-jpeg", "tiled", "raw"}) {
    replay_and_compare(s.browser, s.tmp, s.datasets, s.server.http_port(), {"local", dataset});
  }
  REQUIRE(open_viewer(s.browser, s.server.http_port(), "model=local&dataset=synth-jpeg&size=256") ==
          "");
  s.browser.run("return lf.replay('thesis')");
  screenshot(s.browser, s.tmp, "local");
}

TEST_CASE(
    "on-demand: the thesis path gives lfrender's pixels from exactly the C++ footprints, and "
    "corrupt tiles are errors") {
  Stage s;
  for (const char* dataset : {"synth-raw", "synth-jpeg", "tiled", "raw"}) {
    replay_and_compare(s.browser, s.tmp, s.datasets, s.server.http_port(), {"ondemand", dataset});
    check_footprints(s.browser, s.datasets.path(dataset));
  }
  REQUIRE(open_viewer(s.browser, s.server.http_port(),
                      "model=ondemand&dataset=synth-jpeg&size=256") == "");
  s.browser.run("return lf.replay('thesis')");
  screenshot(s.browser, s.tmp, "ondemand");

  // A tile whose bytes do not match its CRC-32 is an error the page shows, not a picture.
  REQUIRE(open_viewer(s.browser, s.server.http_port(),
                      "model=ondemand&dataset=synth-raw&size=64&prefetch=none") == "");
  const json failed = s.browser.run(R"(
    const c = lf.session.connection, take = c.take_message.bind(c);
    c.take_message = (data) => {
      const b = new Uint8Array(data);
      if (b[5] === 8) b[b.length - 1] ^= 0x55;  // every IMAGE's last data byte
      take(data);
    };
    return lf.view({x: 0.9, y: 0.9, z: 2}).then(() => 'rendered', (e) => e.message);)");
  CHECK(failed.get<std::string>().find("fails its CRC-32") != std::string::npos);
  CHECK(s.browser.run("return lf.error_text()").get<std::string>().find("corrupt data") !=
        std::string::npos);
}

TEST_CASE(
    "remote: the thesis path gives lfrender's frames, raw exactly and JPEG as TurboJPEG decodes "
    "them, and stale views are never requested") {
  Stage s;
  for (const char* frames : {"raw", "jpeg"}) {
    for (const char* dataset : {"synth-raw", "synth-jpeg"}) {
      replay_and_compare(s.browser, s.tmp, s.datasets, s.server.http_port(),
                         {"remote", dataset, frames});
    }
  }
  REQUIRE(open_viewer(s.browser, s.server.http_port(),
                      "model=remote&dataset=synth-jpeg&size=256") == "");
  s.browser.run("return lf.replay('thesis')");
  screenshot(s.browser, s.tmp, "remote");

  // A burst of viewpoints while frames are in flight: each new one replaces the pending one, so
  // the server renders a few, not all, and every one it renders is shown.
  const json burst = s.browser.run(R"(
    const before = lf.counters().frames;
    return lf.server_stats().then((stats) => {
      const shown = [];
      for (let i = 0; i < 40; ++i) shown.push(lf.view({x: -0.8 + 0.04 * i, y: 0.1, z: 4}));
      return Promise.all(shown).then((results) => lf.server_stats().then((after) => ({
        superseded: results.filter((r) => r.superseded).length,
        frames: lf.counters().frames - before,
        renders: after.renders - stats.renders,
      })));
    });)");
  INFO(burst.dump());
  CHECK(burst["frames"].get<int>() + burst["superseded"].get<int>() == 40);
  CHECK(burst["superseded"].get<int>() >= 20);
  CHECK(burst["renders"].get<int>() == burst["frames"].get<int>());
  require_no_errors(s.browser);
}

TEST_CASE("models and datasets switch mid-session, each frame still lfrender's") {
  Stage s;
  REQUIRE(open_viewer(s.browser, s.server.http_port(),
                      "model=local&dataset=synth-raw&size=96x64") == "");
  const json view = {{"x", -0.675972}, {"y", -0.357611}, {"z", 4}};
  for (const auto& [model, dataset, frames] : {std::tuple{"remote", "synth-jpeg", "jpeg"},
                                               {"ondemand", "tiled", "jpeg"},
                                               {"local", "synth-jpeg", "jpeg"},
                                               {"remote", "raw", "raw"},
                                               {"ondemand", "synth-raw", "jpeg"},
                                               {"local", "tiled", "jpeg"}}) {
    const json capture = s.browser.run(
        "return lf.configure({model: arguments[0], dataset: arguments[1], frame_encoding: "
        "arguments[2], scheme: 3})"
        ".then(() => lf.view(arguments[3])).then(() => ({...lf.read_pixels(), view: arguments[3], "
        "counters: lf.counters()}))",
        json::array({model, dataset, frames, view}));
    CHECK(capture["counters"]["model"] == model);
    CHECK(capture["counters"]["dataset"] == dataset);
    check_capture(s.tmp, s.datasets.path(dataset), capture, "quadrilinear",
                  std::string(model) == "remote" && std::string(frames) == "jpeg",
                  std::string("after switching to ") + model + " " + dataset);
  }
  report_measured("switching models and datasets");
  require_no_errors(s.browser);
}

TEST_CASE(
    "keys, the mouse, the wheel and touches move the eye in thesis units, and each move is drawn") {
  Stage s;
  REQUIRE(open_viewer(s.browser, s.server.http_port(),
                      "model=local&dataset=synth-raw&size=96x64") == "");
  const json moves = s.browser.run(R"(
    const canvas = document.getElementById('view');
    const settle = () => lf.session.idle().then(() => lf.navigation.state());
    const key = (k, shift = false) => document.dispatchEvent(new KeyboardEvent('keydown', {key: k, shiftKey: shift, bubbles: true}));
    const pointer = (type, x, y, extra = {}) => canvas.dispatchEvent(new PointerEvent(type, {clientX: x, clientY: y, pointerId: 1, pointerType: 'mouse', bubbles: true, ...extra}));
    const touch = (type, points) => canvas.dispatchEvent(new TouchEvent(type, {cancelable: true, bubbles: true,
      touches: points.map(([x, y], i) => new Touch({identifier: i, target: canvas, clientX: x, clientY: y}))}));
    const out = {};
    const frames = () => lf.counters().frames;
    return (async () => {
      const start = frames();
      key('ArrowLeft'); out.orbit_key = await settle();
      key('ArrowUp', true); out.pan_key = await settle();
      key('-'); out.zoom_key = await settle();
      key('r'); out.reset = await settle();
      pointer('pointerdown', 10, 10, {button: 0}); pointer('pointermove', 58, 10); pointer('pointerup', 58, 10);
      out.drag = await settle();
      canvas.dispatchEvent(new WheelEvent('wheel', {deltaY: 500, bubbles: true, cancelable: true})); out.wheel = await settle();
      key('Home'); await settle();
      touch('touchstart', [[10, 10], [30, 10]]); touch('touchmove', [[0, 10], [40, 10]]); touch('touchend', []);
      out.pinch = await settle();
      out.frames = frames() - start;
      return out;
    })();)");
  INFO(moves.dump());
  CHECK(moves["orbit_key"]["view"]["x"].get<double>() == doctest::Approx(-0.05));
  CHECK(moves["orbit_key"]["look"]["x"].get<double>() == 0);
  CHECK(moves["pan_key"]["view"]["y"].get<double>() == doctest::Approx(0.05));
  CHECK(moves["pan_key"]["look"]["y"].get<double>() == doctest::Approx(0.05));
  CHECK(moves["zoom_key"]["view"]["z"].get<double>() > 4);
  CHECK(moves["reset"]["view"] == json({{"x", 0}, {"y", 0}, {"z", 4}}));
  CHECK(moves["drag"]["view"]["x"].get<double>() <
        0);  // dragging the scene right moves the eye left
  CHECK(moves["drag"]["look"]["x"].get<double>() == 0);
  CHECK(moves["wheel"]["view"]["z"].get<double>() > moves["drag"]["view"]["z"].get<double>());
  CHECK(moves["pinch"]["view"]["z"].get<double>() < 4);  // fingers apart: closer
  CHECK(moves["frames"].get<int>() >= 7);
  require_no_errors(s.browser);
}

// ---- Rooms ------------------------------------------------------------------------------------

// The page's room state once `condition` (a JS expression over `s`, lf.room.state()) holds.
json room_state_when(Browser& browser, const std::string& condition) {
  return browser.run(R"(
    const holds = new Function('s', 'return ' + arguments[0]);
    return new Promise((resolve, reject) => {
      const start = performance.now();
      const poll = () => {
        const s = lf.room.state();
        if (holds(s)) resolve(s);
        else if (performance.now() - start > 10000) reject(new Error('room state never ' + arguments[0] + ': ' + JSON.stringify(s)));
        else setTimeout(poll, 20);
      };
      poll();
    });)",
                     json::array({condition}));
}

TEST_CASE(
    "rooms: a page creates a room, a second page joins it by its link as a viewer and follows the "
    "controller's moves, cannot move it itself, and both leave") {
  Stage s;
  const std::uint16_t port = s.server.http_port();
  const std::string query = "model=local&dataset=synth-raw&size=64x48&scheme=uv-bilinear";
  REQUIRE(open_viewer(s.browser, port, query) == "");

  // A creates the room from its view, and controls it.
  const json created = s.browser.run("return lf.room.create('single')");
  INFO("created: " << created.dump());
  const std::string name = created["member_of"].get<std::string>();
  CHECK(name.size() == 32);
  CHECK(created["role"] == "controller");
  CHECK(created["member"] == 1);
  CHECK(created["in_control"] == true);
  CHECK(created["dataset"] == "synth-raw");
  const std::string link = s.browser.run("return lf.room.link('viewer')").get<std::string>();
  CHECK(link.find("room=" + name) != std::string::npos);
  CHECK(link.find("role=viewer") != std::string::npos);

  // B opens the link: joined as a viewer, at the room's view.
  Browser viewer(s.tmp.path());
  viewer.open(link);
  REQUIRE(viewer.run_error("return lf.ready.then(() => true)") == "");
  const json joined = room_state_when(viewer, "s.sequence > 0");
  INFO("joined: " << joined.dump());
  CHECK(joined["member_of"] == name);
  CHECK(joined["role"] == "viewer");
  CHECK(joined["member"] == 2);
  CHECK(joined["controller"] == 1);
  CHECK(joined["members"] == 2);
  CHECK(joined["in_control"] == false);
  CHECK(joined["view"] == room_state_when(s.browser, "s.sequence > 0")["view"]);
  const std::string status = viewer.run("return lf.room.status_text()").get<std::string>();
  CHECK(status.find("member 2 (viewer)") != std::string::npos);
  CHECK(status.find("member 1 controls") != std::string::npos);
  CHECK(status.find("2 members") != std::string::npos);

  // A moves: B receives that view (the same sequence number and view) and draws it, the pixels
  // lfrender's of the viewpoint.
  const json to = {{"x", 0.45}, {"y", -0.3}, {"z", 3}};
  const json moved = s.browser.run(
      "return lf.view(arguments[0]).then(() => lf.room.moved()).then(() => lf.room.state())",
      json::array({to}));
  INFO("moved: " << moved.dump());
  CHECK(moved["sequence"].get<int>() > joined["sequence"].get<int>());
  CHECK(moved["moves_sent"] == 1);
  CHECK(moved["moves_refused"] == 0);
  const json followed =
      room_state_when(viewer, "s.sequence === " + std::to_string(moved["sequence"].get<int>()));
  CHECK(followed["view"] == moved["view"]);
  CHECK(followed["author"] == 1);
  const json capture = viewer.run(
      "return lf.session.idle().then(() => ({...lf.read_pixels(), view: arguments[0], nav: "
      "lf.navigation.state()}))",
      json::array({to}));
  CHECK(capture["nav"]["view"]["x"].get<double>() == doctest::Approx(0.45));
  CHECK(capture["nav"]["view"]["z"].get<double>() == doctest::Approx(3));
  check_capture(s.tmp, s.datasets.path("synth-raw"), capture, "uv-bilinear", false,
                "a room's viewer following its controller");
  screenshot(viewer, s.tmp, "room");

  // B cannot move it: its keys move nothing and send no MOVE_ROOM; lf.view is refused in the
  // page; a MOVE_ROOM sent anyway is refused by the server (FORBIDDEN), shown in B's errors.
  const json held = viewer.run(R"(
    const before = lf.navigation.state();
    document.dispatchEvent(new KeyboardEvent('keydown', {key: 'ArrowLeft', bubbles: true}));
    document.dispatchEvent(new KeyboardEvent('keydown', {key: 'r', bubbles: true}));
    return lf.session.idle().then(() => lf.view({x: 0, y: 0, z: 4}).then(() => 'moved', (e) => e.message))
      .then((refused) => lf.room.force_move({x: 0, y: 0, z: 4}).then(() => 'moved', (e) => e.message)
      .then((forced) => ({refused, forced, before, after: lf.navigation.state(), inputs: lf.room.refused_inputs(),
                          state: lf.room.state(), errors: lf.errors, status: document.getElementById('status').textContent})));)");
  INFO("held: " << held.dump());
  CHECK(held["after"] == held["before"]);
  CHECK(held["inputs"] == 2);
  CHECK(held["refused"].get<std::string>().find("follows the room's view") != std::string::npos);
  CHECK(held["forced"].get<std::string>().find("forbidden") != std::string::npos);
  CHECK(held["forced"].get<std::string>().find("as a viewer: only controllers move its view") !=
        std::string::npos);
  CHECK(held["state"]["moves_sent"] == 1);  // the forced one alone
  CHECK(held["state"]["moves_refused"] == 1);
  CHECK(held["state"]["sequence"] == moved["sequence"]);
  CHECK(held["status"].get<std::string>().find("member 1 moves the view") != std::string::npos);
  REQUIRE(held["errors"].size() == 1);
  CHECK(held["errors"][0]["source"] == "room");
  CHECK(held["errors"][0]["message"].get<std::string>().find("forbidden") != std::string::npos);
  CHECK(s.browser.run("return lf.room.state().sequence") == moved["sequence"]);

  // A member joins no other room before it leaves.
  CHECK(viewer.run("return lf.room.join('nosuchroom', 'viewer').then(() => '', (e) => e.message)")
            .get<std::string>()
            .find("already a member of room " + name) != std::string::npos);

  // B leaves: ROOM_LEFT counts what it was sent (views, no frames); A's next move no longer
  // reaches it, and A sees one member.
  const json left =
      viewer.run("return lf.room.leave().then((left) => ({left, state: lf.room.state()}))");
  INFO("left: " << left.dump());
  CHECK(left["left"]["views"].get<int>() >= 2);
  CHECK(left["left"]["frames"] == 0);
  CHECK(left["state"]["member_of"] == "");
  CHECK(viewer.run("return lf.room.status_text()").get<std::string>().find("not in a room") !=
        std::string::npos);
  // A room that does not exist, and a role that is not one, are clear errors.
  CHECK(viewer.run("return lf.room.join('nosuchroom', 'viewer').then(() => '', (e) => e.message)")
            .get<std::string>()
            .find("unknown room: no room named \"nosuchroom\"") != std::string::npos);
  CHECK(viewer
            .run("return lf.room.join(arguments[0], 'boss').then(() => '', (e) => e.message)",
                 json::array({name}))
            .get<std::string>()
            .find("room role \"boss\" is not viewer or controller") != std::string::npos);
  const json again = s.browser.run(
      "return lf.view({x: -0.2, y: 0.1, z: 4}).then(() => lf.room.moved()).then(() => "
      "lf.room.state())");
  CHECK(again["sequence"].get<int>() == moved["sequence"].get<int>() + 1);
  CHECK(again["members"] == 1);
  CHECK(viewer.run("return lf.room.state().sequence") == 0);

  // B, showing another dataset now, joins again as a controller: the page is set up on the
  // room's dataset at the room's view; under a single controller, B is not in control while A
  // is, so its keys still move nothing.
  const json waiting = viewer.run(R"(
    return lf.configure({dataset: 'tiled'}).then(() => lf.room.join(arguments[0], 'controller')).then(() => {
      document.dispatchEvent(new KeyboardEvent('keydown', {key: 'ArrowLeft', bubbles: true}));
      return lf.session.idle().then(() => ({...lf.room.state(), shown: lf.counters().dataset, nav: lf.navigation.state()}));
    });)",
                                  json::array({name}));
  INFO("waiting: " << waiting.dump());
  CHECK(waiting["shown"] == "synth-raw");
  CHECK(waiting["nav"]["view"]["x"].get<double>() == doctest::Approx(-0.2));
  CHECK(waiting["nav"]["view"]["y"].get<double>() == doctest::Approx(0.1));
  CHECK(waiting["role"] == "controller");
  CHECK(waiting["member"] == 3);
  CHECK(waiting["controller"] == 1);
  CHECK(waiting["in_control"] == false);
  CHECK(waiting["moves_sent"] == 0);
  CHECK(viewer.run("return lf.room.refused_inputs()") == 3);

  // A leaves: its navigation moves its own view again, with no MOVE_ROOM; control passes to B,
  // whose keys now move the room, from the room's view.
  const json a_left = s.browser.run(
      "return lf.room.leave().then(() => lf.view({x: 0.1, y: 0.1, z: 4})).then(() => "
      "lf.room.state())");
  CHECK(a_left["member_of"] == "");
  CHECK(a_left["moves_sent"] == 2);
  const json in_control = room_state_when(viewer, "s.in_control");
  CHECK(in_control["controller"] == 3);
  CHECK(in_control["author"] == 0);  // the server passed control on
  const json b_moved = viewer.run(R"(
    document.dispatchEvent(new KeyboardEvent('keydown', {key: 'ArrowRight', bubbles: true}));
    return lf.room.moved().then(() => ({state: lf.room.state(), nav: lf.navigation.state(), inputs: lf.room.refused_inputs(),
                                        errors: lf.errors.length}));)");
  INFO("b moved: " << b_moved.dump());
  CHECK(b_moved["state"]["moves_sent"] == 1);
  CHECK(b_moved["state"]["moves_refused"] == 0);
  CHECK(b_moved["state"]["sequence"].get<int>() > in_control["sequence"].get<int>());
  CHECK(b_moved["state"]["author"] == 3);
  CHECK(b_moved["nav"]["view"]["x"].get<double>() == doctest::Approx(-0.2 + 0.05));
  CHECK(b_moved["inputs"] == 3);
  CHECK(b_moved["errors"] == 1);  // the forced move's refusal alone
  CHECK(viewer.run("return lf.room.leave().then((left) => left.frames)") == 0);
  require_no_errors(s.browser);
}

// ---- The server's limits, from the browser ----------------------------------------------------

TEST_CASE(
    "the server's WebSocket limits show as errors in the page: oversized frames, bad tokens, other "
    "origins") {
  TempDir tmp;
  write_test_datasets(tmp.path());
  ServerProcess server(tmp.path(),
                       {"--dataset", (tmp / "tiled").string(), "--http-port", "0", "--threads", "1",
                        "--max-request-bytes", "1024", "--access-token", "s3cret"});
  const std::uint16_t port = server.http_port();
  Browser browser(tmp.path());

  SUBCASE("a wrong token is refused, the right one accepted") {
    const std::string refused = open_viewer(browser, port, "token=wrong&size=64");
    CHECK(refused.find("unauthorized") != std::string::npos);
    CHECK(browser.run("return lf.error_text()").get<std::string>().find("unauthorized") !=
          std::string::npos);
    CHECK(browser.run("return document.getElementById('errors').hidden") == false);
    CHECK(open_viewer(browser, port, "token=s3cret&size=64") == "");
    require_no_errors(browser);
  }

  SUBCASE("a frame over --max-request-bytes closes that connection only") {
    REQUIRE(open_viewer(browser, port, "token=s3cret&size=64&model=remote") == "");
    const json text = browser.run(R"(
      lf.send_raw_frame(11, 4096);
      return new Promise((resolve) => {
        const poll = () => (lf.counters().connected ? setTimeout(poll, 50) : resolve(lf.error_text()));
        poll();
      });)");
    CHECK(text.get<std::string>().find("frame too large") != std::string::npos);
    CHECK(text.get<std::string>().find("closed the connection") != std::string::npos);
    CHECK(server.running());
    // The server serves another page at once, and this one after reconnecting.
    CHECK(open_viewer(browser, port, "token=s3cret&size=64&model=ondemand") == "");
    require_no_errors(browser);
    CHECK(browser.run("return lf.session.connection.close(), lf.reconnect().then(() => "
                      "lf.configure({})).then(() => lf.counters().frames)") == 1);
  }

  SUBCASE("other origins get 403, from a forged header and from another server's page") {
    const UpgradeResult forged = websocket_upgrade(port, "http://evil.example");
    CHECK(forged.status == 403);
    CHECK(forged.body.find("origin http://evil.example is not this server's") != std::string::npos);
    CHECK(websocket_upgrade(port, "http://127.0.0.1:" + std::to_string(port)).status == 101);
    ServerProcess other(
        tmp.path(), {"--dataset", (tmp / "tiled").string(), "--http-port", "0", "--threads", "1"});
    const std::string refused =
        open_viewer(browser, other.http_port(),
                    "token=s3cret&server=ws://127.0.0.1:" + std::to_string(port) + "/ws");
    CHECK(refused.find("refused") != std::string::npos);
    CHECK(browser.run("return lf.error_text()").get<std::string>().find("other origins (403)") !=
          std::string::npos);
    CHECK(server.log().find("WebSocket refused: origin http://127.0.0.1:" +
                            std::to_string(other.http_port())) != std::string::npos);
  }

  SUBCASE("the page's protocol module writes the protocol document's example frames") {
    browser.open(page_url(port, "token=s3cret&autostart=0"));
    const json js = browser.run(R"(
      const p = lf.protocol;
      const hex = (b) => Array.from(b, (x) => x.toString(16).padStart(2, '0')).join('');
      const jpeg = new Uint8Array([0xff, 0xd8, 0xff, 0xe0]);
      const prefix = (b) => hex(b.subarray(0, b.length - 4));
      // The rooms' values (tests/protocol/documented_frames_test.cpp): the first view is RENDER's.
      const first = {eye: {x: -0.649806, y: -0.375056, z: 16}, look_at: {x: 0, y: 0, z: -4}, up: {x: 0, y: 1, z: 0}, fov_y_degrees: 5.72, focal_disparity: 0};
      const moved = {eye: {x: 0.5, y: 0.25, z: 16}, look_at: {x: 0, y: 0, z: -4}, up: {x: 0, y: 1, z: 0}, fov_y_degrees: 5.72, focal_disparity: 1.5};
      const jpeg_frames = {width: 256, height: 256, scheme: 1, encoding: 1, jpeg_quality: 90, subsampling: 0};
      // WantedFrame{}: no frames, the C++ defaults in the other fields.
      const views_alone = {width: 0, height: 0, scheme: 1, encoding: 1, jpeg_quality: 90, subsampling: 0};
      const room = '4f1c0b7e9a2d83c6e5b1f0a7d4c39e28';
      const frames = {
        HELLO: hex(p.encode_frame(1, p.Hello, {min_version: 1, max_version: 1, capabilities: 0, client_name: 'lfloadgen', access_token: ''})),
        WELCOME: hex(p.encode_frame(1, p.Welcome, {version: 1, capabilities: 15, max_request_bytes: 65536, max_in_flight: 64, server_name: 'lfserver'})),
        GET_IMAGE: hex(p.encode_frame(3, p.GetImage, {dataset: 'default', camera_j: 7, camera_k: 8, rect: {x: 64, y: 128, width: 64, height: 64}, encoding: 0})),
        GET_IMAGE_DEPTH: hex(p.encode_frame(3, p.GetImage, {dataset: 'default', camera_j: 7, camera_k: 8, rect: {x: 64, y: 128, width: 64, height: 64}, encoding: 0, layer: p.ImageLayer.kDepth})),
        IMAGE_PREFIX: prefix(p.encode_frame(3, p.ImageData, {camera_j: 7, camera_k: 8, rect: {x: 64, y: 128, width: 64, height: 64}, encoding: 1, crc32: 0x1a2b3c4d, data: jpeg})),
        RENDER: hex(p.encode_frame(4, p.Render, {dataset: 'default', eye: {x: -0.649806, y: -0.375056, z: 16}, look_at: {x: 0, y: 0, z: -4},
                                                 up: {x: 0, y: 1, z: 0}, fov_y_degrees: 5.72, width: 256, height: 256, scheme: 1, encoding: 1,
                                                 jpeg_quality: 90, subsampling: 0})),
        RENDER_REFOCUSED: hex(p.encode_frame(4, p.Render, {dataset: 'default', eye: {x: -0.649806, y: -0.375056, z: 16},
                                                           look_at: {x: 0, y: 0, z: -4}, up: {x: 0, y: 1, z: 0}, fov_y_degrees: 5.72,
                                                           width: 256, height: 256, scheme: 1, encoding: 1, jpeg_quality: 90,
                                                           subsampling: 0, focal_disparity: 1.5})),
        FRAME_PREFIX: prefix(p.encode_frame(4, p.Frame, {width: 256, height: 256, encoding: 1, queued_us: 35, cache_us: 1200, render_us: 2400,
                                                         encode_us: 800, crc32: 0, data: jpeg})),
        ERROR: hex(p.encode_frame(5, p.ErrorReply, {code: 7, message: 'no dataset named "x"'})),
        ERROR_FORBIDDEN: hex(p.encode_frame(2, p.ErrorReply, {code: 18, message: 'token for alice does not allow render'})),
        PING: hex(p.encode_frame(6, p.Ping, {payload: 42})),
        GET_DATASET: hex(p.encode_frame(7, p.GetDataset, {dataset: 'default', encoding: 0})),
        DATASET_END: hex(p.encode_frame(7, p.DatasetEnd, {images: 256, parts: 4096, bytes: 9298612})),
        GET_HOLDERS: hex(p.encode_frame(8, p.GetHolders, {dataset: 'knights'})),
        HOLDERS: hex(p.encode_frame(8, p.Holders, {dataset: 'knights', parts: [
          {first_camera: 0, end_camera: 145, here: 1, servers: ['10.0.0.1:7700']},
          {first_camera: 145, end_camera: 289, here: 0, servers: ['10.0.0.2:7700', '10.0.0.3:7700']}]})),
        CREATE_ROOM: hex(p.encode_frame(9, p.CreateRoom, {dataset: 'default', policy: p.RoomPolicy.kSingleController, role: p.RoomRole.kController,
          wanted: jpeg_frames, view: first})),
        ROOM_JOINED: hex(p.encode_frame(9, p.RoomJoined, {room, dataset: 'default', policy: p.RoomPolicy.kSingleController,
          role: p.RoomRole.kController, member: 1, controller: 1, members: 1})),
        JOIN_ROOM: hex(p.encode_frame(2, p.JoinRoom, {room, role: p.RoomRole.kViewer, wanted: views_alone})),
        MOVE_ROOM: hex(p.encode_frame(10, p.MoveRoom, {view: moved})),
        ROOM_VIEW: hex(p.encode_frame(9, p.RoomViewUpdate, {sequence: 3, author: 1, controller: 1, members: 2, accepted_us: 81234567, view: moved})),
        LEAVE_ROOM: hex(p.encode_frame(11, p.LeaveRoom)),
        ROOM_LEFT: hex(p.encode_frame(11, p.RoomLeft, {views: 42, frames: 42, spoiled: 3})),
      };
      // And back: every whole frame decodes to what was encoded.
      const render = p.decode_frame(p.encode_frame(4, p.Render, {dataset: 'd', eye: {x: 1, y: 2, z: 3}, look_at: {x: 0, y: 0, z: -4},
        up: {x: 0, y: 1, z: 0}, fov_y_degrees: 5, width: 2, height: 3, scheme: 3, encoding: 0, jpeg_quality: 1, subsampling: 1}));
      // A room's messages decode to what was encoded, and their range checks are the C++ ones.
      const view = p.decode_frame(p.encode_frame(9, p.RoomViewUpdate, {sequence: 3, author: 1, controller: 1, members: 2, accepted_us: 5, view: moved})).decoded;
      const refused = (M, m) => p.decode_frame(p.encode_frame(1, M, m)).decoded.what;
      const out_of_range = {
        policy: refused(p.CreateRoom, {dataset: 'd', policy: 2, role: 1, wanted: views_alone, view: first}),
        role: refused(p.JoinRoom, {room, role: 2, wanted: views_alone}),
        size: refused(p.JoinRoom, {room, role: 0, wanted: {...jpeg_frames, width: 0}}),
        quality: refused(p.JoinRoom, {room, role: 0, wanted: {...jpeg_frames, jpeg_quality: 0}}),
        joined: refused(p.RoomJoined, {room, dataset: 'd', policy: 0, role: 3, member: 1, controller: 1, members: 1}),
      };
      return {frames, render: render.decoded.message, type: render.decoded.type.kName, view: view.message, view_type: view.type.kName,
              out_of_range, names: [19, 20].map(p.error_code_name), rooms_bit: p.kCapabilityRooms};)");
    for (const auto& [name, hex] : documented_frames_hex()) {
      CAPTURE(name);
      CHECK(js["frames"][name] == hex);
    }
    CHECK(js["type"] == "RENDER");
    CHECK(js["render"]["eye"]["z"] == 3.0);
    CHECK(js["render"]["scheme"] == 3);
    CHECK(js["view_type"] == "ROOM_VIEW");
    CHECK(js["view"]["sequence"] == 3);
    CHECK(js["view"]["view"]["eye"] == json({{"x", 0.5}, {"y", 0.25}, {"z", 16.0}}));
    CHECK(js["view"]["view"]["focal_disparity"] == 1.5);
    const json& refused = js["out_of_range"];
    CHECK(refused["policy"] == "room policy 2 is not 0 (single controller) or 1 (multiple)");
    CHECK(refused["role"] == "room role 2 is not 0 (viewer) or 1 (controller)");
    CHECK(refused["size"] == "frame size 0x256 is outside 1..16384");
    CHECK(refused["quality"] == "JPEG quality 0 is outside 1..100");
    CHECK(refused["joined"] == "room role 3 is not 0 (viewer) or 1 (controller)");
    CHECK(js["names"] == json({"unknown room", "room membership"}));
    CHECK(js["rooms_bit"] == protocol::kCapabilityRooms);
  }
}

TEST_CASE("the viewer from a TLS server: the page over HTTPS speaks the protocol over WSS") {
  TempDir tmp;
  Datasets datasets = make_datasets(tmp);
  // A self-signed certificate for 127.0.0.1; the test's Chromium ignores certificate errors
  // (webdriver.cpp), the client library's verification is tested in tests/client/tls_test.cpp.
  const fs::path cert = tmp / "server.pem", key = tmp / "server.key";
  const CommandResult made = run_command(
      "openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=127.0.0.1 -addext "
      "subjectAltName=IP:127.0.0.1 -keyout " +
      key.string() + " -out " + cert.string());
  REQUIRE_MESSAGE(made.exit_code == 0, made.output);
  ServerProcess server{
      tmp.path(), with(datasets.server_args(), {"--http-port", "0", "--threads", "1", "--tls-cert",
                                                cert.string(), "--tls-key", key.string()})};
  Browser browser{tmp.path()};
  browser.open("https://127.0.0.1:" + std::to_string(server.http_port()) +
               "/?model=remote&dataset=synth-raw&size=64");
  json ready;
  REQUIRE(browser.run_error("return lf.ready.then(() => true)", &ready) == "");
  CHECK(browser.run("return lf.session.url").get<std::string>() ==
        "wss://127.0.0.1:" + std::to_string(server.http_port()) + "/ws");
  const json shown = browser.run(
      "return lf.view({x: 0.2, y: 0.1, z: 3}).then(() => lf.session.run.totals.frames)");
  CHECK(shown.get<int>() >= 1);
  require_no_errors(browser);
}

// ---- Measurement ------------------------------------------------------------------------------

TEST_CASE(
    "measure (with LF_VIEWER_MEASURE set: scripts/viewer-bench): frames per second, first frame, "
    "bytes per frame" *
    doctest::skip()) {
  const char* out = std::getenv("LF_VIEWER_MEASURE");
  // Skipped, so not a ctest test: scripts/viewer-bench runs it (--no-skip).
  const bool told_where = out != nullptr && *out != '\0';
  REQUIRE_MESSAGE(told_where, "LF_VIEWER_MEASURE names the results file");
  const char* dataset_env = std::getenv("LF_VIEWER_DATASET");
  TempDir tmp;
  const fs::path dataset =
      dataset_env != nullptr && *dataset_env != '\0'
          ? fs::path(dataset_env)
          : synth_dataset("bench-default",
                          "--cameras 16x16 --size 256 --tile-size 64 --encoding jpeg --quality 90");
  const std::string name = dataset.filename().string();
  ServerProcess server(tmp.path(), {"--dataset", dataset.string(), "--http-port", "0"});
  Browser browser(tmp.path(), {.window_width = 900, .window_height = 900});
  std::ostringstream table;
  table << "| model | size | frames | fps | first frame ms | setup MB | setup ms | KB/frame | "
           "render ms | transfer ms | queue ms | server ms |\n"
        << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const char* model : {"local", "remote", "ondemand"}) {
    for (const int size : {256, 512}) {
      // A fresh page per run: time to first frame counts from the page's first request.
      const auto start = std::chrono::steady_clock::now();
      REQUIRE(open_viewer(browser, server.http_port(),
                          std::string("model=") + model + "&dataset=" + name +
                              "&size=" + std::to_string(size)) == "");
      const double first_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      const json r = browser.run(
          "return lf.replay('orbit').then((r) => ({wall_ms: r.wall_ms, points: r.points, c: "
          "lf.counters()}))");
      const json& c = r["c"];
      const int frames = r["points"].get<int>();
      const json& t = c["totals"];
      // Per frame over every frame shown: the first view and the path's.
      const double shown = c["frames"].get<double>();
      const auto per = [&](const char* k) { return t[k].get<double>() / shown; };
      const double fps = frames / (r["wall_ms"].get<double>() / 1000);
      const double setup_mb = c["setup"]["bytes"].get<double>() / 1e6;
      char line[512];
      std::snprintf(
          line, sizeof line,
          "| %s | %d | %d | %.1f | %.0f | %.2f | %.0f | %.1f | %.2f | %.2f | %.2f | %.2f |\n",
          model, size, frames, fps, first_ms, setup_mb, c["setup"]["total_ms"].get<double>(),
          per("bytes") / 1e3, per("render_ms"), per("transfer_ms"), per("queue_ms"),
          per("server_ms"));
      table << line;
      require_no_errors(browser);
    }
  }
  write_file_atomic(out, table.str());
  MESSAGE("\n" << table.str());
}

}  // namespace
}  // namespace lf::testing
