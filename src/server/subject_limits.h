// Internal to src/server: per-subject limits (docs/security.md), so that one user cannot starve
// the rest: connections open at once, and renders per second as a token bucket. A subject is a
// signed token's subject, or the peer's address for a connection without one. Shared by every
// loop, behind a mutex: each connection touches it at HELLO, at its end, and per render.
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>
#include <unordered_map>

namespace lf::server {

class SubjectLimits {
 public:
  using Clock = std::chrono::steady_clock;
  struct Settings {
    int max_connections = 0;        // per subject; 0: no limit
    double renders_per_second = 0;  // per subject; 0: no limit
    double render_burst = 0;        // the bucket's size; 0: max(1, renders_per_second)
  };
  explicit SubjectLimits(Settings settings);

  const Settings& settings() const { return settings_; }
  bool enabled() const;
  // A connection of `subject` opens (after HELLO): false (nothing counted) when the subject has
  // its limit open already. Every open is matched by a close.
  bool open(const std::string& subject);
  void close(const std::string& subject);
  // A render for `subject` at `now`: 0 when allowed (and counted), else the seconds until one
  // would be.
  double take_render(const std::string& subject, Clock::time_point now);

 private:
  struct Entry {
    int connections = 0;
    double tokens = 0;
    Clock::time_point refilled;
  };
  Entry& entry(const std::string& subject, Clock::time_point now);
  void refill(Entry& e, Clock::time_point now) const;

  Settings settings_;
  std::mutex mutex_;
  std::unordered_map<std::string, Entry> entries_;
  std::uint64_t closes_ = 0;
};

}  // namespace lf::server
