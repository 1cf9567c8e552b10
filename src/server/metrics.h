// Internal to src/server: the server's counters in the Prometheus text exposition format (version
// 0.0.4), served at GET /metrics on the HTTP listener. Every series carries a `loop` label: the
// loops count independently (relaxed atomics, read here without stopping them), and a scraper
// sums them.
#pragma once

#include <string>

namespace lf::server {

struct Shared;

// The Content-Type of the text below.
inline constexpr const char* kMetricsContentType = "text/plain; version=0.0.4; charset=utf-8";

std::string prometheus_metrics(const Shared& shared);

}  // namespace lf::server
