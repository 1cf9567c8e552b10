#include "lfbench/web_baseline.h"

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("nginx's configuration keeps everything it writes inside its prefix") {
  bench::NginxSettings s;
  s.prefix = "/tmp/run dir";
  s.root = "/tmp/run dir/www";
  s.port = 8123;
  s.workers = 2;
  s.user = "nobody nogroup";
  const std::string c = bench::nginx_config(s);
  CHECK(c.find("worker_processes 2;") != std::string::npos);
  CHECK(c.find("user nobody nogroup;") != std::string::npos);
  CHECK(c.find("pid \"/tmp/run dir/nginx.pid\";") != std::string::npos);
  CHECK(c.find("listen 127.0.0.1:8123 reuseport;") != std::string::npos);
  CHECK(c.find("root \"/tmp/run dir/www\";") != std::string::npos);
  CHECK(c.find("access_log off;") != std::string::npos);
  CHECK(c.find("sendfile off;") != std::string::npos);
  CHECK(c.find("tcp_nopush off;") != std::string::npos);
  for (const char* temp : {"client_body", "proxy", "fastcgi", "uwsgi", "scgi"}) {
    CHECK(c.find(std::string(temp) + "_temp_path \"/tmp/run dir/tmp/" + temp + "\";") !=
          std::string::npos);
  }
  s.user.clear();
  s.sendfile = true;
  CHECK(bench::nginx_config(s).find("user ") == std::string::npos);
  CHECK(bench::nginx_config(s).find("sendfile on;") != std::string::npos);
}

TEST_CASE("wrk's script cycles through the paths and prints one result line") {
  const std::string one = bench::wrk_script({"/c0/t0.jpg", "/c0/t1.jpg"}, 1);
  CHECK(one.find("\"/c0/t1.jpg\",") != std::string::npos);
  CHECK(one.find("local pipeline = 1\n") != std::string::npos);
  CHECK(one.find("lfbench-wrk requests=%d") != std::string::npos);
  CHECK(bench::wrk_script({"/a"}, 16).find("local pipeline = 16\n") != std::string::npos);
  CHECK_THROWS_AS(bench::wrk_script({}, 1), Error);
  CHECK_THROWS_AS(bench::wrk_script({"/a"}, 0), Error);
}

TEST_CASE("wrk's result line is parsed, and a missing or bad one refused") {
  const std::string output =
      "Running 5s test @ http://127.0.0.1:1/\n  1 threads and 8 connections\n"
      "lfbench-wrk requests=100000 bytes=250000000 duration_us=5000123 connect_errors=0 "
      "read_errors=1 "
      "write_errors=0 status_errors=2 timeouts=0 latency_mean_us=79.5 latency_p50_us=70 "
      "latency_p99_us=210 "
      "latency_max_us=4100\n";
  const bench::WrkResult r = bench::parse_wrk_result(output);
  CHECK(r.requests == 100000);
  CHECK(r.bytes == 250000000);
  CHECK(r.duration_s == doctest::Approx(5.000123));
  CHECK(r.read_errors == 1);
  CHECK(r.status_errors == 2);
  CHECK(r.errors() == 3);
  CHECK(r.latency_mean_us == doctest::Approx(79.5));
  CHECK(r.latency_p99_us == doctest::Approx(210));
  CHECK_THROWS_WITH_AS(bench::parse_wrk_result("Running 5s test\n"),
                       doctest::Contains("no result line"), Error);
  CHECK_THROWS_WITH_AS(bench::parse_wrk_result("lfbench-wrk requests=x\n"),
                       doctest::Contains("bad item 'requests=x'"), Error);
  CHECK_THROWS_WITH_AS(bench::parse_wrk_result("lfbench-wrk requests=1\n"),
                       doctest::Contains("no bytes"), Error);
}

}  // namespace
}  // namespace lf
