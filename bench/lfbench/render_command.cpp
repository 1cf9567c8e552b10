// lfbench render: the renderer's speed and accuracy, measured and written as tables (one CSV each)
// and a plot into an output directory, with the machine and the memory-copy bandwidth of the same
// run. docs/results.md describes each table and how its figures are defined.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <iostream>
#include <set>
#include <sstream>

#include "cli/cli.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/machine.h"
#include "common/parallel.h"
#include "common/parse.h"
#include "lfbench/commands.h"
#include "lfbench/metrics.h"
#include "lfbench/render_bench.h"

namespace lf::lfbench {

namespace po = boost::program_options;
namespace fs = std::filesystem;
using namespace lf::bench;

namespace {

const std::vector<std::string> kTables = {"runtime", "focus",      "real", "jpeg",
                                          "frames",  "complexity", "depth"};

po::options_description render_options() {
  po::options_description options(
      "lfbench render [options]\n\n"
      "Measures the renderer: run time against error per scheme, output size and instruction\n"
      "set level (table 1), the cost of another focal plane and of auto-focus (1b), error on\n"
      "real images by leaving views out on several focal planes (2), JPEG settings (3), scene\n"
      "complexity (4), and a plot of table 1; with --tables frames, remote JPEG frames'\n"
      "render and encode time from RGB8 or from YCbCr planes, accurate and fast DCT, at\n"
      "--sizes (3b); with --tables depth, depth estimated from the images against the exact\n"
      "depth of two synthetic scenes (4b). Prints the tables and writes them as CSV into --out.\n\n"
      "options");
  auto add = options.add_options();
  add("help,h", "show this help");
  add("out,o", po::value<std::string>()->default_value("out/bench"),
      "directory for the CSVs, the plot and the report");
  add("cache", po::value<std::string>(),
      "directory for generated datasets and ground truths (default: --out)");
  add("tables", po::value<std::string>()->default_value("runtime,focus,real,jpeg,complexity"),
      "tables to make (runtime, focus, real, jpeg, frames, complexity, depth)");
  add("headline", "table 1 for the default scheme only (what scripts/demo prints)");
  add("dataset", po::value<std::string>(),
      "synthetic dataset for table 1 (default: generated like lfgen synth's default)");
  add("schemes",
      po::value<std::string>()->default_value(
          "nearest,uv-bilinear,st-bilinear,quadrilinear,depth-corrected"),
      "schemes of table 1");
  add("sizes", po::value<std::string>(), "output sizes of table 1 (default 128,256,512,640)");
  add("simd", po::value<std::string>(),
      ("instruction set levels of table 1, each forced in turn: portable, avx2, avx512; "
       "levels this processor lacks are skipped (default: its best, " +
       to_string(best_simd_level()) + ")")
          .c_str());
  add("views", po::value<int>(), "viewpoints of the thesis's path, 1..11 (default 11)");
  add("warmup", po::value<int>(), "untimed frames per view (default 2)");
  add("repeats", po::value<int>(), "timed frames per view (default 10)");
  add("reference-repeats", po::value<int>(), "timed reference frames per view (default 1)");
  add("memcpy-mib", po::value<int>(), "memcpy buffer size, MiB (default 256)");
  add("real-data",
      po::value<std::string>()->default_value("../shared/data/stanford-lego-knights-17x17"),
      "folder of real camera images for table 2 (skipped if absent)");
  add("real-config",
      po::value<std::string>()->default_value("configs/import/stanford-lego-knights.json"),
      "its import settings (lfgen import --config)");
  cli::add_threads_option(options, hardware_threads(), "threads for generation and ray tracing");
  options.add_options()(
      "quick",
      "tiny inputs, single frames: a smoke test of every table in seconds, not a measurement");
  cli::add_quiet_option(options);
  cli::add_log_level_option(options);
  return options;
}

// The levels named by --simd, ascending.
std::set<SimdLevel> named_simd_levels(const std::string& list) {
  std::set<SimdLevel> levels;
  for (const std::string& name : parse_list(list)) {
    try {
      levels.insert(parse_simd_level(name));
    } catch (const Error& e) {
      throw cli::UsageError(std::string("--simd: ") + e.what());
    }
  }
  return levels;
}

// "portable, avx2", for the report.
std::string joined(const std::vector<SimdLevel>& levels) {
  std::string text;
  for (const SimdLevel level : levels) text += (text.empty() ? "" : ", ") + to_string(level);
  return text;
}

// A run as the command line asks for it: the settings every table shares, the tables, and the
// memory-copy buffer.
struct Run {
  RenderBenchSettings s;
  std::set<SimdLevel> named_levels;  // by --simd, including levels this processor lacks
  std::set<std::string> tables;
  int memcpy_mib = 256;
  bool wants(const char* table) const { return tables.count(table) > 0; }
};

Run read_run(const po::variables_map& vm, int argc, const char* const* argv) {
  Run run;
  RenderBenchSettings& s = run.s;
  s.quick = vm.count("quick") > 0;
  s.progress = !cli::quiet(vm);
  s.out_dir = vm["out"].as<std::string>();
  s.cache_dir = vm.count("cache") ? fs::path(vm["cache"].as<std::string>()) : s.out_dir;
  s.threads = cli::threads(vm);
  s.command = "lfbench " + cli::command_line(argc, argv);
  const auto int_option = [&](const char* name, int normal, int quick, int lo, int hi) {
    const int value = vm.count(name) ? vm[name].as<int>() : (s.quick ? quick : normal);
    if (value < lo || value > hi) {
      throw cli::UsageError("--" + std::string(name) + " must be in " + std::to_string(lo) + ".." +
                            std::to_string(hi));
    }
    return value;
  };
  s.views = int_option("views", 11, 2, 1, 11);
  s.warmup = int_option("warmup", 2, 0, 0, 1000);
  s.repeats = int_option("repeats", 10, 1, 1, 100000);
  s.reference_repeats = int_option("reference-repeats", 1, 1, 1, 1000);
  run.memcpy_mib = int_option("memcpy-mib", 256, 16, 1, 16384);
  for (const std::string& name : parse_list(vm["schemes"].as<std::string>())) {
    s.schemes.push_back(parse_scheme(name));
  }
  const std::string sizes =
      vm.count("sizes") ? vm["sizes"].as<std::string>() : (s.quick ? "16,32" : "128,256,512,640");
  for (const std::string& size : parse_list(sizes)) {
    s.sizes.push_back(static_cast<int>(parse_int(size, 1, kMaxViewSize)));
  }
  // Table 1's levels: those named that this processor has (the report names the others).
  run.named_levels = vm.count("simd") ? named_simd_levels(vm["simd"].as<std::string>())
                                      : std::set<SimdLevel>{best_simd_level()};
  s.simd_levels.clear();
  for (const SimdLevel level : run.named_levels) {
    if (level <= best_simd_level()) s.simd_levels.push_back(level);
  }
  if (s.simd_levels.empty()) {
    throw cli::UsageError("--simd: this processor has none of the levels named (its best is " +
                          to_string(best_simd_level()) + ")");
  }
  for (const std::string& t : parse_list(vm["tables"].as<std::string>())) {
    if (std::find(kTables.begin(), kTables.end(), t) == kTables.end()) {
      throw cli::UsageError("unknown table '" + t +
                            "' (runtime, focus, real, jpeg, frames, complexity, depth)");
    }
    run.tables.insert(t);
  }
  if (vm.count("headline")) {
    run.tables = {"runtime"};
    s.schemes = {Scheme::kUVBilinear};
  }
  if (vm.count("dataset")) s.dataset = vm["dataset"].as<std::string>();
  s.real_data = vm["real-data"].as<std::string>();
  s.real_config = vm["real-config"].as<std::string>();
  return run;
}

// One core's memory-copy bandwidth, what the run-time table compares the renderer with.
Summary copy_bandwidth(const Run& run) {
  return memcpy_bandwidth(static_cast<std::size_t>(run.memcpy_mib) << 20, run.s.quick ? 2 : 7);
}

// What the tables write: to stdout and the report alike.
class Report {
 public:
  explicit Report(const fs::path& dir) : dir_(dir) {}
  // Text that is not a table.
  void add(const std::string& text) {
    text_ << text;
    std::cout << text;
  }
  // A table, printed and written as CSV.
  void emit(const Table& table, const std::string& file) {
    table.print(std::cout);
    std::cout << std::flush;
    std::ostringstream text;
    table.print(text);
    text_ << text.str();
    table.write_csv(dir_ / file);
    spdlog::info("wrote {}", (dir_ / file).string());
  }
  void write(const std::string& file) const {
    write_file_atomic(dir_ / file, text_.str());
    spdlog::info("wrote {}", (dir_ / file).string());
  }

 private:
  fs::path dir_;
  std::ostringstream text_;
};

// The run's circumstances first, what a reader needs to judge every figure below: the command,
// the machine and its memory-copy bandwidth (measured here, and returned).
Summary write_circumstances(const Run& run, Report& report) {
  std::ostringstream text;
  const Machine machine = describe_machine();
  text << "lfbench render" << (run.s.quick ? " (quick: a smoke test, not a measurement)" : "")
       << "\n"
       << "command: " << run.s.command << "\n"
       << "machine: " << machine.cpu_model << ", " << machine.cores << " cores, load average "
       << machine.load_average << " at start\n";
  if (run.wants("runtime")) {
    text << "instruction set levels of table 1: " << joined(run.s.simd_levels)
         << (run.s.simd_levels.size() > 1 ? ", forced in turn" : "")
         << " (this processor's best: " << to_string(best_simd_level()) << ")\n";
    for (const SimdLevel level : run.named_levels) {
      if (level > best_simd_level()) {
        text << "  " << to_string(level) << ": skipped, this processor lacks it\n";
      }
    }
  }
  const Summary copy = copy_bandwidth(run);
  text << "memcpy, one core, " << run.memcpy_mib << " MiB x " << copy.count
       << ", bytes read + written: median " << fixed(copy.median, 2) << " GB/s (min "
       << fixed(copy.min, 2) << ", max " << fixed(copy.max, 2) << ")\n";
  report.add(text.str());
  std::cout << std::flush;
  return copy;
}

// The synthetic dataset of tables 1, 1b, 3b and 5: --dataset, or the default one generated.
Dataset synthetic_dataset(const RenderBenchSettings& s) {
  return s.dataset.empty() ? cached_synthetic_dataset(s, s.quick ? "quick" : "default",
                                                      runtime_dataset_params(s.quick))
                           : Dataset::open(s.dataset, Verify::kStructure);
}

// Table 1 (run time against error) and its plot.
void runtime_table_and_plot(const RenderBenchSettings& s, double memcpy_gb_per_s, Report& report) {
  const Dataset dataset = synthetic_dataset(s);
  const Table runtime = runtime_table(s, dataset, memcpy_gb_per_s);
  report.emit(runtime, "runtime.csv");
  report.add(plot_runtime(s, runtime) + "\n");
}

// Table 2 (real data), or a note that its folder is missing.
void real_tables(const RenderBenchSettings& s, Report& report) {
  if (const auto real = real_data_tables(s)) {
    report.emit(real->fit, "real_fit.csv");
    report.emit(real->leave_out, "real.csv");
  } else {
    report.add("\nReal data: skipped, no folder " + s.real_data.string() + "\n");
  }
}

}  // namespace

int render(int argc, const char* const* argv) {
  return cli::run("lfbench render", [&] {
    const po::options_description options = render_options();
    po::variables_map vm;
    if (!cli::parse(argc, argv, options, vm)) return 0;
    cli::setup_logging(vm);
    const Run run = read_run(vm, argc, argv);
    const RenderBenchSettings& s = run.s;
    fs::create_directories(s.out_dir);

    Report report(s.out_dir);
    const Summary copy = write_circumstances(run, report);
    if (run.wants("runtime")) runtime_table_and_plot(s, copy.median, report);
    if (run.wants("focus")) report.emit(focus_table(s, synthetic_dataset(s)), "focus.csv");
    if (run.wants("real")) real_tables(s, report);
    if (run.wants("jpeg")) report.emit(jpeg_table(s), "jpeg.csv");
    if (run.wants("frames")) report.emit(frame_table(s, synthetic_dataset(s)), "frames.csv");
    if (run.wants("complexity")) report.emit(complexity_table(s), "complexity.csv");
    if (run.wants("depth")) report.emit(depth_table(s, synthetic_dataset(s)), "depth.csv");

    // Noise: the same copy again after all the work; a wide gap says the machine was busy.
    const Summary after = copy_bandwidth(run);
    std::ostringstream tail;
    tail << "\nmemcpy again at the end: median " << fixed(after.median, 2) << " GB/s (min "
         << fixed(after.min, 2) << ", max " << fixed(after.max, 2) << "); load average "
         << describe_machine().load_average << " at the end\n";
    report.add(tail.str());
    report.write("report.txt");
    return 0;
  });
}

}  // namespace lf::lfbench
