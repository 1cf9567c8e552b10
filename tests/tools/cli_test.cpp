// The options every program repeats, as the cli helper adds and reads them.
#include "cli/cli.h"

#include <sstream>

#include "testing/testing.h"

namespace lf {
namespace {

namespace po = boost::program_options;

po::variables_map parse(const po::options_description& options, std::vector<const char*> argv) {
  argv.insert(argv.begin(), "program");
  po::variables_map vm;
  REQUIRE(cli::parse(static_cast<int>(argv.size()), argv.data(), options, vm));
  return vm;
}

TEST_CASE("threads, quiet and log level: one spelling, the program's default and help") {
  po::options_description options("options");
  int loops = 3;
  cli::add_threads_option(options, &loops, "event loops");
  cli::add_quiet_option(options);
  cli::add_log_level_option(options);
  std::ostringstream help;
  help << options;
  CHECK(help.str().find("--threads arg (=3)") != std::string::npos);
  CHECK(help.str().find("event loops") != std::string::npos);
  CHECK(help.str().find("-q [ --quiet ]") != std::string::npos);
  CHECK(help.str().find("no progress line") != std::string::npos);
  CHECK(help.str().find("--log-level arg (=info)") != std::string::npos);
  CHECK(help.str().find("trace, debug, info, warn, error, off") != std::string::npos);

  const po::variables_map given = parse(options, {"--threads", "5", "-q", "--log-level", "warn"});
  CHECK(loops == 5);
  CHECK(cli::quiet(given));
  CHECK(given["log-level"].as<std::string>() == "warn");
  loops = 3;
  const po::variables_map defaults = parse(options, {});
  CHECK(loops == 3);
  CHECK_FALSE(cli::quiet(defaults));
  CHECK(defaults["log-level"].as<std::string>() == "info");
}

TEST_CASE("--threads reads back as at least one thread") {
  po::options_description options("options");
  cli::add_threads_option(options, 4, "worker threads");
  CHECK(cli::threads(parse(options, {})) == 4);
  CHECK(cli::threads(parse(options, {"--threads", "2"})) == 2);
  CHECK(cli::threads(parse(options, {"--threads", "0"})) == 1);
}

}  // namespace
}  // namespace lf
