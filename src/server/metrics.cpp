#include "server/metrics.h"

#include <fmt/format.h>

#include <iterator>

#include "protocol/messages.h"
#include "server/shared.h"

namespace lf::server {

namespace proto = lf::protocol;

namespace {

// Histogram bounds in microseconds: powers of two, which are edges of LogHistogram's buckets, so
// each cumulative count is exact. 64 us to 4.2 s.
constexpr int kFirstBoundLog2 = 6;
constexpr int kLastBoundLog2 = 22;

// An error code's label: its name in lower case with underscores ("unknown_dataset").
std::string code_label(proto::ErrorCode code) {
  std::string label = proto::to_string(code);
  for (char& ch : label) {
    if (ch == ' ' || ch == '-') ch = '_';
  }
  return label;
}

class Exposition {
 public:
  void family(const char* name, const char* type, const char* help) {
    fmt::format_to(std::back_inserter(out_), "# HELP {} {}\n# TYPE {} {}\n", name, help, name,
                   type);
  }
  void sample(const char* name, const std::string& labels, std::uint64_t value) {
    if (labels.empty()) {
      fmt::format_to(std::back_inserter(out_), "{} {}\n", name, value);
    } else {
      fmt::format_to(std::back_inserter(out_), "{}{{{}}} {}\n", name, labels, value);
    }
  }
  // One histogram's series, from microsecond samples, in seconds.
  void histogram(const char* name, const std::string& labels, const LogHistogram& h) {
    for (int e = kFirstBoundLog2; e <= kLastBoundLog2; ++e) {
      const std::uint64_t bound_us = std::uint64_t{1} << e;
      fmt::format_to(std::back_inserter(out_), "{}_bucket{{{},le=\"{}\"}} {}\n", name, labels,
                     static_cast<double>(bound_us) * 1e-6, h.count_below(bound_us));
    }
    fmt::format_to(std::back_inserter(out_), "{}_bucket{{{},le=\"+Inf\"}} {}\n", name, labels,
                   h.count());
    fmt::format_to(std::back_inserter(out_), "{}_sum{{{}}} {}\n", name, labels,
                   static_cast<double>(h.sum()) * 1e-6);
    fmt::format_to(std::back_inserter(out_), "{}_count{{{}}} {}\n", name, labels, h.count());
  }
  std::string take() { return std::move(out_); }

 private:
  std::string out_;
};

std::string loop_label(const Loop& loop) {
  return fmt::format("loop=\"{}\"", loop.index());
}

LoopStats& stats_of(const Loop* loop) {
  return const_cast<Loop*>(loop)->stats();
}

std::uint64_t read(const std::atomic<std::uint64_t>& counter) {
  return counter.load(std::memory_order_relaxed);
}

// A counter family with one series per loop.
void per_loop(Exposition& x, const Shared& shared, const char* name, const char* help,
              std::atomic<std::uint64_t> LoopStats::*counter, const char* type = "counter") {
  x.family(name, type, help);
  for (const Loop* loop : shared.loops) {
    x.sample(name, loop_label(*loop), read(stats_of(loop).*counter));
  }
}

}  // namespace

std::string prometheus_metrics(const Shared& shared) {
  Exposition x;
  x.family("lfserver_uptime_seconds", "gauge", "Seconds since the server started.");
  x.sample("lfserver_uptime_seconds", "",
           micros_between(shared.started, std::chrono::steady_clock::now()) / 1'000'000);

  x.family("lfserver_connections_open", "gauge", "Protocol connections open (TCP and WebSocket).");
  for (const Loop* loop : shared.loops) {
    x.sample("lfserver_connections_open", loop_label(*loop),
             stats_of(loop).connections_open.load(std::memory_order_relaxed));
  }
  x.family("lfserver_rooms_open", "gauge", "Rooms with at least one member.");
  x.sample("lfserver_rooms_open", "", shared.rooms.size());
  per_loop(x, shared, "lfserver_connections_total", "Protocol connections accepted.",
           &LoopStats::connections_total);

  x.family("lfserver_requests_total", "counter", "Requests received, by message type.");
  for (const Loop* loop : shared.loops) {
    const LoopStats& s = stats_of(loop);
    for (std::size_t type = 0; type < s.requests_by_type.size(); ++type) {
      const std::uint64_t n = read(s.requests_by_type[type]);
      if (n == 0) continue;
      x.sample("lfserver_requests_total",
               fmt::format("{},type=\"{}\"", loop_label(*loop),
                           proto::name_of(static_cast<proto::MessageType>(type))),
               n);
    }
  }
  x.family("lfserver_errors_total", "counter", "ERROR replies sent, by error code.");
  for (const Loop* loop : shared.loops) {
    const LoopStats& s = stats_of(loop);
    for (std::size_t code = 0; code < s.errors_by_code.size(); ++code) {
      const std::uint64_t n = read(s.errors_by_code[code]);
      if (n == 0) continue;
      x.sample("lfserver_errors_total",
               fmt::format("{},code=\"{}\"", loop_label(*loop),
                           code_label(static_cast<proto::ErrorCode>(code))),
               n);
    }
  }
  per_loop(x, shared, "lfserver_renders_total", "Frames rendered for RENDER requests and rooms.",
           &LoopStats::renders);
  per_loop(x, shared, "lfserver_image_parts_total",
           "Images and tiles sent over the protocol, dataset streams included.",
           &LoopStats::image_parts);
  per_loop(x, shared, "lfserver_received_bytes_total", "Protocol bytes received.",
           &LoopStats::bytes_in);
  per_loop(x, shared, "lfserver_sent_bytes_total", "Protocol bytes sent.", &LoopStats::bytes_out);
  per_loop(x, shared, "lfserver_http_requests_total",
           "HTTP requests answered (WebSocket upgrades "
           "excepted).",
           &LoopStats::http_requests);
  per_loop(x, shared, "lfserver_http_sent_bytes_total", "HTTP response body bytes sent.",
           &LoopStats::http_bytes_out);
  per_loop(x, shared, "lfserver_frames_spoiled_total",
           "Spoilable renders, and renders of a room's view, superseded by a newer one before "
           "their work started.",
           &LoopStats::spoiled_frames);
  per_loop(x, shared, "lfserver_room_updates_spoiled_total",
           "Room updates replaced by a newer one while their member was still reading an older.",
           &LoopStats::room_spoiled);
  per_loop(x, shared, "lfserver_cache_hits_total",
           "Tiles a render found decoded in the server's cache.", &LoopStats::cache_hits);
  per_loop(x, shared, "lfserver_cache_misses_total", "Tiles a render had to decode.",
           &LoopStats::cache_misses);

  const auto histograms = [&](const char* name, const char* help,
                              AtomicLogHistogram LoopStats::*member) {
    x.family(name, "histogram", help);
    for (const Loop* loop : shared.loops) {
      x.histogram(name, loop_label(*loop), (stats_of(loop).*member).snapshot());
    }
  };
  histograms("lfserver_queue_seconds",
             "Time a render waited in its loop's work queue before it started.",
             &LoopStats::queue_us);
  histograms("lfserver_render_seconds",
             "Time a render job took: footprint, decoding, blend and encode.",
             &LoopStats::render_us);
  histograms("lfserver_encode_seconds", "Time a remote frame's JPEG encode took.",
             &LoopStats::encode_us);
  return x.take();
}

}  // namespace lf::server
