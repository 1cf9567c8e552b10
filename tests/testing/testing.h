// Helpers shared by the test suites: temporary directories, running the project's programs,
// deterministic test images.
#pragma once

#include <doctest/doctest.h>

#include <cstdint>
#include <filesystem>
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

// A program built by this project (bin/ of the build tree, from LF_BIN_DIR).
std::string program(const std::string& name);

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

// The repository's root (LF_SOURCE_DIR, set by ctest).
std::filesystem::path source_dir();

// The shared data folder beside the project (LF_SHARED_DIR), or empty if absent.
std::filesystem::path shared_data_dir();

}  // namespace lf::testing
