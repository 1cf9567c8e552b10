// The web-server baseline of lfbench server: nginx serving the dataset's stored tiles as files
// on loopback, driven by wrk with a Lua script that cycles through the files. Pure text in and
// out (the configuration, the script, wrk's result line), so it is tested without either program.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace lf::bench {

struct NginxSettings {
  std::filesystem::path prefix;  // nginx -p: logs, pid file, temporary directories
  std::filesystem::path root;    // the files served
  std::uint16_t port = 0;        // on 127.0.0.1
  int workers = 1;
  std::string user;       // the `user` directive (only meaningful as root); empty: none
  bool sendfile = false;  // off: read and write, faster for files of a few kilobytes
};

// A configuration for serving static files as fast as nginx can: the given workers, one listening
// socket per worker (reuseport), no access log, an open-file cache holding every file, keep-alive
// connections that last the whole run, and every path nginx writes inside the prefix. Never
// tcp_nopush: with sendfile it holds pipelined responses back (about 40 ms a batch here).
std::string nginx_config(const NginxSettings& settings);

// nginx as a proxy cache in front of lfserver's HTTP listener on `upstream_port`, the settings of
// configs/nginx-tile-cache.conf (tiles kept as their Cache-Control says, one fetch per missing
// tile), tuned like nginx_config() for the measurement (no access log, long keep-alive). `root`
// and `sendfile` are not used.
std::string nginx_cache_config(const NginxSettings& settings, std::uint16_t upstream_port,
                               const std::filesystem::path& cache_dir);

// A wrk script that requests `paths` in turn, each wrk thread starting at its own place in the
// list, `pipeline` requests per write (1: wrk's usual one request in flight per connection; more:
// wrk sends that many at once and waits for all their responses before sending again), and prints
// one line of results (parse_wrk_result) when done.
std::string wrk_script(const std::vector<std::string>& paths, int pipeline);

struct WrkResult {
  std::uint64_t requests = 0;  // responses completed
  std::uint64_t bytes = 0;     // bytes read, headers included
  double duration_s = 0;
  std::uint64_t connect_errors = 0, read_errors = 0, write_errors = 0, status_errors = 0,
                timeouts = 0;
  double latency_mean_us = 0;  // per request with pipeline 1; per batch otherwise
  double latency_p50_us = 0, latency_p99_us = 0, latency_max_us = 0;
  std::uint64_t errors() const {
    return connect_errors + read_errors + write_errors + status_errors + timeouts;
  }
};
// Finds the script's result line in wrk's output; throws lf::Error if it is missing or malformed.
WrkResult parse_wrk_result(std::string_view output);

}  // namespace lf::bench
