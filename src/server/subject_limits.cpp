#include "server/subject_limits.h"

#include <algorithm>

namespace lf::server {

SubjectLimits::SubjectLimits(Settings settings) : settings_(settings) {
  if (settings_.render_burst <= 0)
    settings_.render_burst = std::max(1.0, settings_.renders_per_second);
}

SubjectLimits::Entry& SubjectLimits::entry(const std::string& subject, Clock::time_point now) {
  const auto [it, added] = entries_.try_emplace(subject);
  if (added) {
    it->second.tokens = settings_.render_burst;
    it->second.refilled = now;
  }
  return it->second;
}

void SubjectLimits::refill(Entry& e, Clock::time_point now) const {
  const double elapsed = std::chrono::duration<double>(now - e.refilled).count();
  e.tokens = std::min(settings_.render_burst, e.tokens + elapsed * settings_.renders_per_second);
  e.refilled = now;
}

bool SubjectLimits::enabled() const {
  return settings_.max_connections > 0 || settings_.renders_per_second > 0;
}

bool SubjectLimits::open(const std::string& subject) {
  if (!enabled()) return true;
  const std::lock_guard lock(mutex_);
  Entry& e = entry(subject, Clock::now());
  if (settings_.max_connections > 0 && e.connections >= settings_.max_connections) return false;
  ++e.connections;
  return true;
}

void SubjectLimits::close(const std::string& subject) {
  if (!enabled()) return;
  const std::lock_guard lock(mutex_);
  const auto it = entries_.find(subject);
  if (it != entries_.end()) --it->second.connections;
  // A subject is forgotten once it has nothing to remember: no connection, and a full bucket
  // (it cannot refill the bucket by reconnecting). Checked for all now and then, so that
  // subjects gone with a partial bucket do not accumulate.
  const auto now = Clock::now();
  const auto forgettable = [&](Entry& e) {
    refill(e, now);
    return e.connections <= 0 && e.tokens >= settings_.render_burst;
  };
  if (++closes_ % 1024 == 0) {
    for (auto e = entries_.begin(); e != entries_.end();) {
      e = forgettable(e->second) ? entries_.erase(e) : std::next(e);
    }
  } else if (it != entries_.end() && forgettable(it->second)) {
    entries_.erase(it);
  }
}

double SubjectLimits::take_render(const std::string& subject, Clock::time_point now) {
  if (settings_.renders_per_second <= 0) return 0;  // (a subject's entry exists: it is open)
  const std::lock_guard lock(mutex_);
  Entry& e = entry(subject, now);
  refill(e, now);
  if (e.tokens >= 1) {
    e.tokens -= 1;
    return 0;
  }
  return (1 - e.tokens) / settings_.renders_per_second;
}

}  // namespace lf::server
