// What every command-line program shares: error reporting and exit codes, logging set-up,
// and the option syntaxes.
#pragma once

#include <boost/program_options.hpp>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace lf::cli {

namespace po = boost::program_options;

// Exit codes: 0 success, 1 a failure while working, 2 bad usage (flags, values).
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

// Thrown for bad usage; run() prints it with a pointer to --help.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Runs `body`, printing "<program>: error: ..." for lf::Error (exit 1) and
// "<program>: ... (see --help)" for usage errors (exit 2).
int run(const std::string& program, const std::function<int()>& body);

// Parses argv against `options` (which must include "help") into `vm`; unknown flags and
// missing required options are usage errors. Returns false after printing the help if --help
// was given.
bool parse(int argc, const char* const* argv, const po::options_description& options,
           po::variables_map& vm, const po::positional_options_description* positional = nullptr);

// spdlog's default logger to stderr, "[time] [level] message"; level by name (trace .. off).
void setup_logging(const std::string& level);

// ---- The options every program repeats: added where the program has them, read back after
// parse().

// --threads N, with the program's own default and meaning ("worker threads", "render threads").
void add_threads_option(po::options_description& options, int default_threads, const char* help);
// The same, parsed straight into `*threads` (a configuration's field), its value the default.
void add_threads_option(po::options_description& options, int* threads, const char* help);
// -q/--quiet: no progress line.
void add_quiet_option(po::options_description& options);
// --log-level: trace, debug, info (the default), warn, error or off.
void add_log_level_option(po::options_description& options);

// --threads as given, at least 1.
int threads(const po::variables_map& vm);
// Whether --quiet was given.
bool quiet(const po::variables_map& vm);
// setup_logging() at the level --log-level names.
void setup_logging(const po::variables_map& vm);

// Raises the soft limit on open files to the hard limit (servers and load generators hold a
// socket per client); returns the new limit.
long raise_open_file_limit();

std::string command_line(int argc, const char* const* argv);

// SIGINT and SIGTERM set a flag that long work polls (interrupted()), so it can stop between
// items and let its writer remove what it staged: an interrupted run leaves nothing behind.
void stop_on_signals();
bool interrupted();

// A program of subcommands ("lfgen synth ..."): prints `usage` for no arguments (exit 2) or
// --help (exit 0), runs the named command with the arguments after the program's name, and calls
// an unknown command bad usage.
using Subcommand = std::function<int(int argc, const char* const* argv)>;
int run_subcommands(const std::string& program, const std::string& usage, int argc,
                    const char* const* argv,
                    const std::vector<std::pair<std::string, Subcommand>>& commands);
std::string utc_timestamp();  // ISO 8601, seconds

}  // namespace lf::cli
