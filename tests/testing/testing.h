// Helpers shared by the test suites: temporary directories, running the project's programs,
// deterministic test images, waiting for a condition.
#pragma once

#include <doctest/doctest.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>

#include "common/image.h"

namespace lf::testing {

// A fresh directory under the system's temporary directory, removed with its contents.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// A program built by this project (bin/ of this build tree; the environment variable
// LF_BIN_DIR overrides it).
std::string program(const std::string& name);
// The source tree (LF_SOURCE_DIR overrides it).
std::filesystem::path source_dir();

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};
// Runs a shell command line, capturing its output.
CommandResult run_command(const std::string& command_line);

// Uniform random noise: the hardest content for interpolation tests.
Image noise_image(int width, int height, std::uint64_t seed);
// Smooth gradients with some structure: what JPEG round trips are judged on.
Image smooth_image(int width, int height, std::uint64_t seed);

// Polls `condition` (after 1 ms, then at doubling intervals up to 50 ms) until it holds or
// `timeout` has passed; returns whether it held. What tests wait on instead of sleeping for a
// guessed time: REQUIRE_MESSAGE(wait_until(...), "what did not happen").
[[nodiscard]] bool wait_until(const std::function<bool()>& condition,
                              std::chrono::milliseconds timeout);

// docs/protocol.md's example frames by the name of their `<!-- frame: NAME -->` marker: the hex
// digits of each, as the document writes them, without the whitespace between bytes.
std::map<std::string, std::string> documented_frames_hex();

// The data folder of ../shared beside the project (LF_SHARED_DIR overrides the shared folder),
// or empty if absent: tests that need it skip.
std::filesystem::path shared_data_dir();

}  // namespace lf::testing
