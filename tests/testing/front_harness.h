// Integration-test harness for the fronts of a deployment: the shipped configuration files, an
// HTTP GET on a fresh connection, and a real nginx proxy cache running
// configs/nginx-tile-cache.conf in front of an lfserver's HTTP listener.
#pragma once

#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/process.h"

namespace lf::testing {

// Every occurrence of `from` in `text` replaced by `to`; fails the test when there is none.
std::string replace_all(std::string text, const std::string& from, const std::string& to);
// A file of configs/ in the source tree.
std::string config_file(const std::string& name);
// A program from Debian's packages, or empty with a message saying the test is skipped without it.
std::filesystem::path required_program(const std::string& name);

// One HTTP GET on a fresh loopback connection, with extra header fields (10 s to answer).
boost::beast::http::response<boost::beast::http::string_body> http_get(
    std::uint16_t port, const std::string& target,
    const std::vector<std::pair<std::string, std::string>>& fields = {});

// nginx (`program`) running configs/nginx-tile-cache.conf in front of an lfserver's HTTP port,
// with every path it writes in `dir`; up (answering GET /datasets/) when constructed.
class NginxCache {
 public:
  NginxCache(const std::filesystem::path& program, const std::filesystem::path& dir,
             std::uint16_t lfserver_http);
  std::uint16_t port() const { return port_; }

 private:
  std::uint16_t port_ = 0;
  std::optional<ChildProcess> process_;
};

}  // namespace lf::testing
