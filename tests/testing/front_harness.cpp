#include "testing/front_harness.h"

#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http/read.hpp>
#include <boost/beast/http/write.hpp>

#include "common/file_io.h"
#include "testing/testing.h"

namespace lf::testing {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace fs = std::filesystem;

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  REQUIRE_MESSAGE(text.find(from) != std::string::npos, "no \"" << from << "\" to replace");
  for (std::size_t at = text.find(from); at != std::string::npos;
       at = text.find(from, at + to.size())) {
    text.replace(at, from.size(), to);
  }
  return text;
}

std::string config_file(const std::string& name) {
  return read_text_file(source_dir() / "configs" / name);
}

fs::path required_program(const std::string& name) {
  const fs::path p = find_program(name, {"/usr/sbin", "/sbin"});
  if (p.empty()) MESSAGE("skipped: " << name << " is not installed (scripts/install-deps)");
  return p;
}

http::response<http::string_body> http_get(
    std::uint16_t port, const std::string& target,
    const std::vector<std::pair<std::string, std::string>>& fields) {
  asio::io_context io;
  asio::ip::tcp::socket socket(io);
  socket.connect({asio::ip::address_v4::loopback(), port});
  const timeval timeout{10, 0};
  ::setsockopt(socket.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  http::request<http::string_body> r(http::verb::get, target, 11);
  r.set(http::field::host, "127.0.0.1");
  for (const auto& [name, value] : fields) r.set(name, value);
  http::write(socket, r);
  beast::flat_buffer buffer;
  http::response<http::string_body> response;
  http::read(socket, buffer, response);
  return response;
}

NginxCache::NginxCache(const fs::path& program, const fs::path& dir, std::uint16_t lfserver_http) {
  fs::create_directories(dir / "cache");
  fs::create_directories(dir / "tmp");
  port_ = free_loopback_port();
  std::string site = config_file("nginx-tile-cache.conf");
  site = replace_all(site, "/var/cache/nginx/lightfield", (dir / "cache").string());
  site = replace_all(site, "server 127.0.0.1:7421;",
                     "server 127.0.0.1:" + std::to_string(lfserver_http) + ";");
  site = replace_all(site, "listen 127.0.0.1:8080;",
                     "listen 127.0.0.1:" + std::to_string(port_) + ";");
  write_file_atomic(dir / "tile-cache.conf", site);
  std::string conf = "worker_processes 1;\n";
  // As root, the worker stays root: the test's directories are the test user's alone.
  if (::geteuid() == 0) conf += "user root;\n";
  conf += "pid " + (dir / "nginx.pid").string() + ";\nerror_log " + (dir / "error.log").string() +
          " warn;\nevents { worker_connections 1024; }\nhttp {\n";
  conf += "  access_log off;\n";
  for (const char* temp : {"client_body", "proxy", "fastcgi", "uwsgi", "scgi"}) {
    conf += "  " + std::string(temp) + "_temp_path " + (dir / "tmp" / temp).string() + ";\n";
  }
  conf += "  include " + (dir / "tile-cache.conf").string() + ";\n}\n";
  write_file_atomic(dir / "nginx.conf", conf);
  process_.emplace(std::vector<std::string>{program.string(), "-p", dir.string() + "/", "-c",
                                            (dir / "nginx.conf").string(), "-e",
                                            (dir / "error.log").string(), "-g", "daemon off;"},
                   dir / "nginx.out");
  const bool up = wait_until(
      [&] {
        try {
          return http_get(port_, "/datasets/").result() == http::status::ok;
        } catch (const std::exception&) {
          return false;
        }
      },
      std::chrono::seconds(10));
  REQUIRE_MESSAGE(up, "nginx did not start:\n"
                          << process_->log() << read_text_file(dir / "error.log"));
}

}  // namespace lf::testing
