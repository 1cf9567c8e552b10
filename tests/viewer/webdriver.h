// A headless Chromium driven through chromedriver (W3C WebDriver over HTTP, Boost.Beast and
// nlohmann-json): just what the viewer's tests need — open a page, run a script (a returned
// promise is awaited), take a screenshot. Chromium runs WebGL2 in software (SwiftShader) and
// makes no connection of its own beyond the pages it is sent to.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/process.h"

namespace lf::testing {

struct BrowserOptions {
  int window_width = 900;
  int window_height = 600;
  int script_timeout_ms = 120000;
};

class Browser {
 public:
  // Starts chromedriver on a free loopback port and one Chromium session with a fresh profile in
  // `dir`. Fails the test (with chromedriver's log) when either cannot start.
  explicit Browser(const std::filesystem::path& dir, BrowserOptions options = {});
  ~Browser();
  Browser(const Browser&) = delete;
  Browser& operator=(const Browser&) = delete;

  void open(const std::string& url);
  // Runs `script` as a function body with `args` (arguments[0], ...) and returns its value; a
  // promise it returns is awaited. A script error fails the test with the browser's message.
  nlohmann::json run(const std::string& script,
                     const nlohmann::json& args = nlohmann::json::array());
  // As run(), but returns the error text instead of failing (empty when it succeeded).
  std::string run_error(const std::string& script, nlohmann::json* value = nullptr);
  std::vector<std::uint8_t> screenshot_png();
  std::string driver_log() const;

  // Where chromium and chromedriver are, or empty.
  static std::filesystem::path chromium();
  static std::filesystem::path chromedriver();

 private:
  nlohmann::json request(const std::string& method, const std::string& path,
                         const nlohmann::json& body, int* status = nullptr);
  std::optional<ChildProcess> driver_;
  std::uint16_t port_ = 0;
  std::string session_;
};

// The HTTP status a WebSocket upgrade to 127.0.0.1:port/ws with this Origin header gets (101 when
// accepted), and the body of a refusal.
struct UpgradeResult {
  int status = 0;
  std::string body;
};
UpgradeResult websocket_upgrade(std::uint16_t port, const std::string& origin);

// Decodes base64 (the pixels a page returns).
std::vector<std::uint8_t> decode_base64(const std::string& text);

}  // namespace lf::testing
