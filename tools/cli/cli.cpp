#include "cli/cli.h"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <iostream>

#include "common/error.h"

namespace lf::cli {

int run(const std::string& program, const std::function<int()>& body) {
  try {
    return body();
  } catch (const UsageError& e) {
    std::cerr << program << ": " << e.what() << " (see " << program << " --help)\n";
    return kExitUsage;
  } catch (const po::error& e) {
    std::cerr << program << ": " << e.what() << " (see " << program << " --help)\n";
    return kExitUsage;
  } catch (const Error& e) {
    std::cerr << program << ": error: " << e.what() << "\n";
    return kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << program << ": internal error: " << e.what() << "\n";
    return kExitFailure;
  }
}

bool parse(int argc, const char* const* argv, const po::options_description& options,
           po::variables_map& vm, const po::positional_options_description* positional) {
  po::command_line_parser parser(argc, argv);
  parser.options(options);
  if (positional != nullptr) parser.positional(*positional);
  po::store(parser.run(), vm);
  if (vm.count("help") > 0) {
    std::cout << options << "\n";
    return false;
  }
  po::notify(vm);
  return true;
}

void setup_logging(const std::string& level) {
  auto logger = spdlog::stderr_color_mt("lf");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%^%l%$] %v");
  const auto parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off")
    throw UsageError("unknown log level '" + level + "'");
  spdlog::set_level(parsed);
}

void add_threads_option(po::options_description& options, int default_threads, const char* help) {
  options.add_options()("threads", po::value<int>()->default_value(default_threads), help);
}

void add_threads_option(po::options_description& options, int* threads, const char* help) {
  options.add_options()("threads", po::value<int>(threads)->default_value(*threads), help);
}

void add_quiet_option(po::options_description& options) {
  options.add_options()("quiet,q", "no progress line");
}

void add_log_level_option(po::options_description& options) {
  options.add_options()("log-level", po::value<std::string>()->default_value("info"),
                        "trace, debug, info, warn, error, off");
}

int threads(const po::variables_map& vm) {
  return std::max(1, vm["threads"].as<int>());
}

bool quiet(const po::variables_map& vm) {
  return vm.count("quiet") > 0;
}

void setup_logging(const po::variables_map& vm) {
  setup_logging(vm["log-level"].as<std::string>());
}

long raise_open_file_limit() {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0) return -1;
  if (limit.rlim_cur < limit.rlim_max) {
    limit.rlim_cur = limit.rlim_max;
    setrlimit(RLIMIT_NOFILE, &limit);
    getrlimit(RLIMIT_NOFILE, &limit);
  }
  return static_cast<long>(limit.rlim_cur);
}

std::string command_line(int argc, const char* const* argv) {
  std::string out;
  for (int i = 0; i < argc; ++i) {
    if (i > 0) out += ' ';
    out += argv[i];
  }
  return out;
}

namespace {

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void on_stop_signal(int) {
  g_interrupted = 1;
}

}  // namespace

void stop_on_signals() {
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
}

bool interrupted() {
  return g_interrupted != 0;
}

int run_subcommands(const std::string& program, const std::string& usage, int argc,
                    const char* const* argv,
                    const std::vector<std::pair<std::string, Subcommand>>& commands) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    std::cout << usage;
    return argc < 2 ? kExitUsage : 0;
  }
  for (const auto& [name, command] : commands) {
    if (name == argv[1]) return command(argc - 1, argv + 1);
  }
  std::cerr << program << ": unknown command '" << argv[1] << "' (see " << program << " --help)\n";
  return kExitUsage;
}

std::string utc_timestamp() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

}  // namespace lf::cli
