// Internal to src/server: what every loop and session of one server can reach.
#pragma once

#include <spdlog/logger.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <vector>

#include "protocol/messages.h"
#include "server/access.h"
#include "server/catalog.h"
#include "server/loop.h"
#include "server/rooms.h"
#include "server/server.h"
#include "server/static_files.h"
#include "server/subject_limits.h"

namespace lf::server {

struct Shared {
  Shared(const ServerConfig& c, const Catalog& d)
      : config(c),
        catalog(d),
        limits({.max_connections = c.max_connections_per_subject,
                .renders_per_second = c.renders_per_second_per_subject,
                .render_burst = c.render_burst}) {}

  const ServerConfig& config;
  const Catalog& catalog;
  // Who may connect, with what rights: replaced whole when SIGHUP reloads the token secret,
  // read by every loop (a connection keeps the one it was admitted by).
  std::shared_ptr<const AccessGate> gate() const { return gate_.load(); }
  void set_gate(AccessGate gate) {
    gate_.store(std::make_shared<const AccessGate>(std::move(gate)));
  }
  SubjectLimits limits;
  StaticFiles web;  // the viewer's files, when the HTTP listener is on
  Rooms rooms;
  std::vector<Loop*> loops;
  std::atomic<int> open_connections{0};
  std::shared_ptr<spdlog::logger> access_log;  // null when off
  std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();

  protocol::Stats stats() const;

 private:
  std::atomic<std::shared_ptr<const AccessGate>> gate_{std::make_shared<const AccessGate>()};
};

}  // namespace lf::server
