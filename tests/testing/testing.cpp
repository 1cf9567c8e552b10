#include "testing/testing.h"

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <sstream>
#include <thread>

#include "common/file_io.h"

namespace lf::testing {

TempDir::TempDir() {
  std::random_device rd;
  for (int attempt = 0; attempt < 100; ++attempt) {
    auto candidate = std::filesystem::temp_directory_path() / ("lf-test-" + std::to_string(rd()));
    if (std::filesystem::create_directory(candidate)) {
      path_ = candidate;
      return;
    }
  }
  FAIL("cannot create a temporary directory");
}

TempDir::~TempDir() {
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

namespace {

std::filesystem::path configured(const char* variable, const char* built_in) {
  const char* value = std::getenv(variable);
  return value != nullptr && *value != '\0' ? std::filesystem::path(value)
                                            : std::filesystem::path(built_in);
}

}  // namespace

std::string program(const std::string& name) {
  return (configured("LF_BIN_DIR", LF_TEST_BIN_DIR) / name).string();
}

std::filesystem::path source_dir() {
  return configured("LF_SOURCE_DIR", LF_TEST_SOURCE_DIR);
}

CommandResult run_command(const std::string& command_line) {
  CommandResult result;
  const std::string full = command_line + " 2>&1";
  FILE* pipe = ::popen(full.c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::array<char, 4096> buffer;
  std::size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    result.output.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

Image noise_image(int width, int height, std::uint64_t seed) {
  Image image(width, height);
  std::mt19937_64 rng(seed);
  for (auto& byte : image.pixels) byte = static_cast<std::uint8_t>(rng() >> 56);
  return image;
}

Image smooth_image(int width, int height, std::uint64_t seed) {
  Image image(width, height);
  const double phase = static_cast<double>(seed % 1000) * 0.01;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const double fx = static_cast<double>(x) / width, fy = static_cast<double>(y) / height;
      const auto c = [](double v) {
        return static_cast<std::uint8_t>(std::lround(127.5 + 127.5 * std::sin(v)));
      };
      image.set(x, y, {c(6 * fx + phase), c(5 * fy - phase), c(4 * (fx + fy) + 2 * phase)});
    }
  }
  return image;
}

bool wait_until(const std::function<bool()>& condition, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::chrono::milliseconds pause(1);
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(pause);
    pause = std::min(2 * pause, std::chrono::milliseconds(50));
  }
  return true;
}

std::map<std::string, std::string> documented_frames_hex() {
  const std::string doc = read_text_file(source_dir() / "docs" / "protocol.md");
  std::map<std::string, std::string> frames;
  const std::string marker = "<!-- frame: ";
  for (std::size_t at = doc.find(marker); at != std::string::npos; at = doc.find(marker, at + 1)) {
    const std::size_t name_end = doc.find(" -->", at);
    const std::string name = doc.substr(at + marker.size(), name_end - at - marker.size());
    const std::size_t open = doc.find("```text\n", name_end);
    const std::size_t close = doc.find("```", open + 8);
    std::istringstream hex(doc.substr(open + 8, close - open - 8));
    std::string byte, all;
    while (hex >> byte) all += byte;
    frames[name] = all;
  }
  return frames;
}

std::filesystem::path shared_data_dir() {
  const std::filesystem::path data = configured("LF_SHARED_DIR", LF_TEST_SHARED_DIR) / "data";
  return std::filesystem::exists(data) ? data : std::filesystem::path{};
}

}  // namespace lf::testing
