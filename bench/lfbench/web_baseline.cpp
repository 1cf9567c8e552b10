#include "lfbench/web_baseline.h"

#include <charconv>
#include <map>

#include "common/error.h"

namespace lf::bench {

namespace {

// nginx and Lua strings in double quotes, with what would end them escaped.
std::string quoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

std::string nginx_config(const NginxSettings& s) {
  const auto path = [&](const char* name) { return quoted((s.prefix / name).string()); };
  std::string c =
      "# Written by lfbench server: nginx serving a dataset's stored tiles as files on loopback.\n";
  c += "worker_processes " + std::to_string(s.workers) + ";\n";
  if (!s.user.empty()) c += "user " + s.user + ";\n";
  c += "pid " + path("nginx.pid") + ";\n";
  c += "error_log " + path("error.log") + " warn;\n";
  c += "events {\n  worker_connections 4096;\n}\n";
  c += "http {\n"
       "  access_log off;\n"
       "  sendfile " +
       std::string(s.sendfile ? "on" : "off") +
       ";\n"
       "  tcp_nopush off;\n"
       "  tcp_nodelay on;\n"
       "  keepalive_timeout 300s;\n"
       "  keepalive_requests 1000000000;\n"
       "  open_file_cache max=100000 inactive=600s;\n"
       "  open_file_cache_valid 600s;\n"
       "  types {\n    image/jpeg jpg;\n  }\n"
       "  default_type application/octet-stream;\n";
  for (const char* temp : {"client_body", "proxy", "fastcgi", "uwsgi", "scgi"}) {
    c += "  " + std::string(temp) + "_temp_path " + quoted((s.prefix / "tmp" / temp).string()) +
         ";\n";
  }
  c += "  server {\n"
       "    listen 127.0.0.1:" +
       std::to_string(s.port) +
       " reuseport;\n"
       "    root " +
       quoted(s.root.string()) +
       ";\n"
       "    location / {\n    }\n"
       "  }\n"
       "}\n";
  return c;
}

std::string nginx_cache_config(const NginxSettings& s, std::uint16_t upstream_port,
                               const std::filesystem::path& cache_dir) {
  const auto path = [&](const char* name) { return quoted((s.prefix / name).string()); };
  std::string c =
      "# Written by lfbench server: an nginx proxy cache in front of lfserver's HTTP.\n";
  c += "worker_processes " + std::to_string(s.workers) + ";\n";
  if (!s.user.empty()) c += "user " + s.user + ";\n";
  c += "pid " + path("nginx.pid") + ";\n";
  c += "error_log " + path("error.log") + " warn;\n";
  c += "events {\n  worker_connections 4096;\n}\n";
  c += "http {\n"
       "  access_log off;\n"
       "  tcp_nodelay on;\n"
       "  keepalive_timeout 300s;\n"
       "  keepalive_requests 1000000000;\n";
  for (const char* temp : {"client_body", "proxy", "fastcgi", "uwsgi", "scgi"}) {
    c += "  " + std::string(temp) + "_temp_path " + quoted((s.prefix / "tmp" / temp).string()) +
         ";\n";
  }
  c += "  proxy_cache_path " + quoted(cache_dir.string()) +
       " levels=1:2 keys_zone=lightfield_tiles:64m max_size=10g inactive=30d use_temp_path=off;\n";
  c += "  upstream lightfield_http {\n    server 127.0.0.1:" + std::to_string(upstream_port) +
       ";\n    keepalive 32;\n  }\n";
  c += "  server {\n"
       "    listen 127.0.0.1:" +
       std::to_string(s.port) +
       " reuseport;\n"
       "    location /datasets/ {\n"
       "      proxy_pass http://lightfield_http;\n"
       "      proxy_http_version 1.1;\n"
       "      proxy_set_header Connection \"\";\n"
       "      proxy_cache lightfield_tiles;\n"
       "      proxy_cache_lock on;\n"
       "      proxy_cache_revalidate on;\n"
       "    }\n"
       "  }\n"
       "}\n";
  return c;
}

std::string wrk_script(const std::vector<std::string>& paths, int pipeline) {
  if (paths.empty()) throw Error("wrk script: no paths to request");
  if (pipeline < 1) throw Error("wrk script: pipeline must be at least 1");
  std::string s =
      "-- Written by lfbench server: requests the files in turn, each thread from its own place in "
      "the\n"
      "-- list, " +
      std::to_string(pipeline) +
      " request(s) per write, and prints one line of results.\n"
      "local paths = {\n";
  for (const std::string& p : paths) s += "  " + quoted(p) + ",\n";
  s += "}\n"
       "local pipeline = " +
       std::to_string(pipeline) +
       "\n"
       "local threads = 0\n"
       "function setup(thread)\n"
       "  thread:set(\"first\", threads)\n"
       "  threads = threads + 1\n"
       "end\n"
       "local requests = {}\n"
       "local at = 1\n"
       "function init(args)\n"
       "  for i, p in ipairs(paths) do requests[i] = wrk.format(nil, p) end\n"
       "  at = ((first or 0) * 1009) % #requests + 1\n"
       "end\n"
       "function request()\n"
       "  if pipeline == 1 then\n"
       "    local r = requests[at]\n"
       "    at = at % #requests + 1\n"
       "    return r\n"
       "  end\n"
       "  local batch = {}\n"
       "  for k = 1, pipeline do\n"
       "    batch[k] = requests[at]\n"
       "    at = at % #requests + 1\n"
       "  end\n"
       "  return table.concat(batch)\n"
       "end\n"
       "function done(summary, latency, requests)\n"
       "  local e = summary.errors\n"
       "  io.write(string.format(\"lfbench-wrk requests=%d bytes=%d duration_us=%d "
       "connect_errors=%d read_errors=%d \" ..\n"
       "    \"write_errors=%d status_errors=%d timeouts=%d latency_mean_us=%.1f latency_p50_us=%d "
       "latency_p99_us=%d \" ..\n"
       "    \"latency_max_us=%d\\n\", summary.requests, summary.bytes, summary.duration, "
       "e.connect, e.read, e.write,\n"
       "    e.status, e.timeout, latency.mean, latency:percentile(50), latency:percentile(99), "
       "latency.max))\n"
       "end\n";
  return s;
}

WrkResult parse_wrk_result(std::string_view output) {
  const std::string_view tag = "lfbench-wrk ";
  const std::size_t start = output.rfind(tag);
  if (start == std::string_view::npos)
    throw Error("wrk printed no result line (did the script run?)");
  std::string_view line = output.substr(start + tag.size());
  line = line.substr(0, line.find('\n'));
  std::map<std::string, double, std::less<>> values;
  while (!line.empty()) {
    const std::size_t end = std::min(line.find(' '), line.size());
    const std::string_view item = line.substr(0, end);
    line.remove_prefix(std::min(end + 1, line.size()));
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    const auto bad = [&] {
      return Error("wrk's result line has a bad item '" + std::string(item) + "'");
    };
    if (eq == std::string_view::npos) throw bad();
    double value = 0;
    const auto [ptr, ec] = std::from_chars(item.data() + eq + 1, item.data() + item.size(), value);
    if (ec != std::errc() || ptr != item.data() + item.size()) throw bad();
    values.emplace(std::string(item.substr(0, eq)), value);
  }
  const auto get = [&](const char* key) {
    const auto it = values.find(key);
    if (it == values.end()) throw Error(std::string("wrk's result line has no ") + key);
    return it->second;
  };
  const auto count = [&](const char* key) { return static_cast<std::uint64_t>(get(key)); };
  WrkResult r;
  r.requests = count("requests");
  r.bytes = count("bytes");
  r.duration_s = get("duration_us") * 1e-6;
  r.connect_errors = count("connect_errors");
  r.read_errors = count("read_errors");
  r.write_errors = count("write_errors");
  r.status_errors = count("status_errors");
  r.timeouts = count("timeouts");
  r.latency_mean_us = get("latency_mean_us");
  r.latency_p50_us = get("latency_p50_us");
  r.latency_p99_us = get("latency_p99_us");
  r.latency_max_us = get("latency_max_us");
  if (!(r.duration_s > 0)) throw Error("wrk's result line gives no duration");
  return r;
}

}  // namespace lf::bench
