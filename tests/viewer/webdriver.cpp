#include "webdriver.h"

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "common/process.h"
#include "testing/testing.h"

namespace lf::testing {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

struct HttpResult {
  int status = 0;
  std::string body;
};

// One HTTP request on a fresh loopback connection; status 0 when nothing answers.
HttpResult http_request(std::uint16_t port, http::verb verb, const std::string& target,
                        const std::string& body) {
  asio::io_context io;
  beast::tcp_stream stream(io);
  beast::error_code ec;
  stream.expires_after(std::chrono::seconds(300));
  stream.connect(asio::ip::tcp::endpoint(asio::ip::address_v4::loopback(), port), ec);
  if (ec) return {};
  http::request<http::string_body> request(verb, target, 11);
  request.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  request.set(http::field::content_type, "application/json; charset=utf-8");
  request.body() = body;
  request.prepare_payload();
  http::write(stream, request, ec);
  if (ec) return {};
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(256u << 20);
  http::read(stream, buffer, parser, ec);
  if (ec) return {};
  return {static_cast<int>(parser.get().result_int()), parser.get().body()};
}

}  // namespace

fs::path Browser::chromium() {
  for (const char* name : {"chromium", "chromium-browser", "google-chrome"}) {
    if (const fs::path p = find_program(name); !p.empty()) return p;
  }
  return {};
}

fs::path Browser::chromedriver() {
  return find_program("chromedriver");
}

Browser::Browser(const fs::path& dir, BrowserOptions options) {
  const fs::path driver = chromedriver(), browser = chromium();
  REQUIRE_MESSAGE(!driver.empty(),
                  "chromedriver is not installed (scripts/install-deps installs chromium-driver)");
  REQUIRE_MESSAGE(!browser.empty(), "chromium is not installed (scripts/install-deps installs it)");
  port_ = free_loopback_port();
  const fs::path log = dir / ("chromedriver-" + std::to_string(port_) + ".log");
  driver_.emplace(std::vector<std::string>{driver.string(), "--port=" + std::to_string(port_),
                                           "--log-level=WARNING"},
                  log);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (true) {
    const HttpResult status = http_request(port_, http::verb::get, "/status", "");
    if (status.status == 200 && json::parse(status.body, nullptr, false)
                                    .value("value", json::object())
                                    .value("ready", false))
      break;
    if (!driver_->running()) FAIL("chromedriver exited at start-up:\n" << driver_->log());
    if (std::chrono::steady_clock::now() > deadline)
      FAIL("chromedriver did not start:\n" << driver_->log());
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const fs::path profile = dir / ("chromium-profile-" + std::to_string(port_));
  fs::create_directories(profile);
  // Software WebGL2 (SwiftShader through ANGLE), and nothing that calls out: this machine's
  // network is closed, and a test should not depend on it anyway.
  const json args = {"--headless=new", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                     "--no-sandbox", "--disable-gpu-sandbox", "--no-first-run",
                     "--disable-background-networking", "--disable-component-update",
                     "--disable-sync", "--disable-default-apps", "--disable-extensions",
                     // The tests' TLS servers have certificates of their own making.
                     "--ignore-certificate-errors", "--user-data-dir=" + profile.string(),
                     "--window-size=" + std::to_string(options.window_width) + "," +
                         std::to_string(options.window_height)};
  const json capabilities = {
      {"capabilities",
       {{"alwaysMatch",
         {{"browserName", "chrome"},
          {"goog:chromeOptions", {{"binary", browser.string()}, {"args", args}}}}}}}};
  int status = 0;
  const json created = request("POST", "/session", capabilities, &status);
  REQUIRE_MESSAGE(status == 200, "no browser session: " << created.dump() << "\n"
                                                        << driver_->log());
  session_ = created["value"]["sessionId"].get<std::string>();
  request("POST", "/session/" + session_ + "/timeouts",
          {{"script", options.script_timeout_ms}, {"pageLoad", 60000}});
}

Browser::~Browser() {
  if (!session_.empty()) http_request(port_, http::verb::delete_, "/session/" + session_, "");
  if (driver_) driver_->stop(15, 10);
}

json Browser::request(const std::string& method, const std::string& path, const json& body,
                      int* status) {
  const http::verb verb = method == "GET"      ? http::verb::get
                          : method == "DELETE" ? http::verb::delete_
                                               : http::verb::post;
  const HttpResult r = http_request(port_, verb, path, verb == http::verb::post ? body.dump() : "");
  if (status) *status = r.status;
  REQUIRE_MESSAGE(r.status != 0, "chromedriver did not answer " << method << " " << path << "\n"
                                                                << driver_->log());
  json parsed = json::parse(r.body, nullptr, false);
  REQUIRE_MESSAGE(!parsed.is_discarded(),
                  "chromedriver's answer is not JSON: " << r.body.substr(0, 400));
  if (status == nullptr && r.status != 200)
    FAIL("WebDriver " << method << " " << path << ": " << parsed.dump().substr(0, 2000));
  return parsed;
}

void Browser::open(const std::string& url) {
  request("POST", "/session/" + session_ + "/url", {{"url", url}});
}

std::string Browser::run_error(const std::string& script, json* value) {
  int status = 0;
  const json r = request("POST", "/session/" + session_ + "/execute/sync",
                         {{"script", script}, {"args", json::array()}}, &status);
  if (status == 200) {
    if (value) *value = r["value"];
    return {};
  }
  const json& v = r["value"];
  return v.value("error", std::string("error")) + ": " + v.value("message", std::string());
}

json Browser::run(const std::string& script, const json& args) {
  int status = 0;
  const json r = request("POST", "/session/" + session_ + "/execute/sync",
                         {{"script", script}, {"args", args}}, &status);
  if (status != 200) {
    const json& v = r["value"];
    FAIL("script failed: " << v.value("message", v.dump()).substr(0, 3000)
                           << "\nscript: " << script.substr(0, 400));
  }
  return r["value"];
}

std::vector<std::uint8_t> Browser::screenshot_png() {
  const json r = request("GET", "/session/" + session_ + "/screenshot", json());
  return decode_base64(r["value"].get<std::string>());
}

std::string Browser::driver_log() const {
  return driver_ ? driver_->log() : std::string();
}

UpgradeResult websocket_upgrade(std::uint16_t port, const std::string& origin) {
  // The handshake written out (a browser's, but for the Origin), so that a refusal's status and
  // body are read as they come.
  asio::io_context io;
  beast::tcp_stream stream(io);
  stream.expires_after(std::chrono::seconds(20));
  stream.connect(asio::ip::tcp::endpoint(asio::ip::address_v4::loopback(), port));
  http::request<http::empty_body> request(http::verb::get, "/ws", 11);
  request.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  request.set(http::field::upgrade, "websocket");
  request.set(http::field::connection, "Upgrade");
  request.set(http::field::sec_websocket_key, "dGhlIHNhbXBsZSBub25jZQ==");
  request.set(http::field::sec_websocket_version, "13");
  request.set(http::field::origin, origin);
  http::write(stream, request);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  beast::error_code ec;
  http::read_header(stream, buffer, parser, ec);
  UpgradeResult result{ec ? 0 : static_cast<int>(parser.get().result_int()), {}};
  if (!ec && result.status != 101) {
    http::read(stream, buffer, parser, ec);
    result.body = parser.get().body();
  }
  return result;
}

std::vector<std::uint8_t> decode_base64(const std::string& text) {
  static const std::string kAlphabet =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::vector<std::uint8_t> out;
  out.reserve(text.size() / 4 * 3);
  std::uint32_t bits = 0;
  int count = 0;
  for (const char c : text) {
    if (c == '=') break;
    const std::size_t v = kAlphabet.find(c);
    if (v == std::string::npos) continue;
    bits = (bits << 6) | static_cast<std::uint32_t>(v);
    count += 6;
    if (count >= 8) {
      count -= 8;
      out.push_back(static_cast<std::uint8_t>(bits >> count));
    }
  }
  return out;
}

}  // namespace lf::testing
