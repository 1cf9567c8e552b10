// The measurement window shared by every load of lfbench server: connections on a few io_context
// threads, counted between two snapshots taken after they have all connected and warmed up, with
// the server's CPU time and this process's read at the same two moments.
#include <utility>  // before Asio: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/co_spawn.hpp>
#include <thread>

#include "common/error.h"
#include "lfbench/server_bench.h"

namespace lf::bench {

namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;

void LoadControl::fail(const std::string& what) {
  std::lock_guard lock(error_mutex);
  if (errors.fetch_add(1) == 0) first_error = what;
}

void spawn_connection(asio::io_context& io, LoadControl& control,
                      asio::awaitable<void> connection) {
  asio::co_spawn(io, std::move(connection), [&control](std::exception_ptr e) {
    if (e) {
      try {
        std::rethrow_exception(e);
      } catch (const std::exception& x) {
        control.fail(x.what());
      }
    }
    ++control.finished;
  });
}

void add_latencies(Measurement& m, const std::vector<LogHistogram>& latencies) {
  for (const LogHistogram& h : latencies) m.latency_us.merge(h);
  m.latency_mean_us = m.latency_us.mean();
  m.latency_p50_us = static_cast<double>(m.latency_us.percentile(0.5));
  m.latency_p99_us = static_cast<double>(m.latency_us.percentile(0.99));
}

namespace {

struct Snapshot {
  Clock::time_point time;
  std::uint64_t requests = 0, payload_bytes = 0, wire_bytes = 0;
  CpuTime server, client;
};

Snapshot snapshot(const std::vector<LoadCounters>& counters,
                  const std::function<CpuTime()>& server_cpu) {
  Snapshot s;
  s.server = server_cpu();
  s.client = self_cpu();
  s.time = Clock::now();
  for (const LoadCounters& c : counters) {
    s.requests += c.requests.load(std::memory_order_relaxed);
    s.payload_bytes += c.payload_bytes.load(std::memory_order_relaxed);
    s.wire_bytes += c.wire_bytes.load(std::memory_order_relaxed);
  }
  return s;
}

// Sleeps until `until`, or until a connection has failed.
void wait_until(Clock::time_point until, const LoadControl& control) {
  while (Clock::now() < until && control.errors.load() == 0) {
    std::this_thread::sleep_for(
        std::min<Clock::duration>(until - Clock::now(), std::chrono::milliseconds(20)));
  }
}

}  // namespace

Measurement measure_load(const LoadRun& run, std::vector<LoadCounters>& counters,
                         LoadControl& control,
                         const std::function<void(asio::io_context&, int)>& start,
                         const std::function<CpuTime()>& server_cpu) {
  std::vector<std::unique_ptr<asio::io_context>> contexts;
  for (int t = 0; t < run.threads; ++t) contexts.push_back(std::make_unique<asio::io_context>(1));
  for (int c = 0; c < run.connections; ++c)
    start(*contexts[static_cast<std::size_t>(c % run.threads)], c);
  Measurement m;
  {
    std::vector<std::jthread> threads;
    for (auto& io : contexts) threads.emplace_back([&io] { io->run(); });
    const auto connect_deadline = Clock::now() + std::chrono::seconds(30);
    while (control.connected.load() < run.connections && control.errors.load() == 0 &&
           Clock::now() < connect_deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (control.connected.load() < run.connections && control.errors.load() == 0) {
      control.fail("only " + std::to_string(control.connected.load()) + " of " +
                   std::to_string(run.connections) + " connections were made within 30 s");
    }
    wait_until(Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(run.warmup_s)),
               control);
    const Snapshot first = snapshot(counters, server_cpu);
    control.measuring = true;
    wait_until(first.time + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(run.duration_s)),
               control);
    const Snapshot last = snapshot(counters, server_cpu);
    control.measuring = false;
    control.stop = true;
    // Connections finish what is in flight and close; one that hangs is cut off.
    const auto stop_deadline = Clock::now() + std::chrono::seconds(30);
    while (control.finished.load() < run.connections && Clock::now() < stop_deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (control.finished.load() < run.connections) {
      control.fail(std::to_string(run.connections - control.finished.load()) +
                   " connections did not finish within 30 s");
      for (auto& io : contexts) io->stop();
    }
    m.requests = last.requests - first.requests;
    m.payload_bytes = last.payload_bytes - first.payload_bytes;
    m.wire_bytes = last.wire_bytes - first.wire_bytes;
    m.seconds = std::chrono::duration<double>(last.time - first.time).count();
    m.server_cpu = last.server - first.server;
    m.client_cpu = last.client - first.client;
  }
  m.errors = control.errors.load();
  m.first_error = control.first_error;
  if (m.errors > 0) throw Error("the load failed: " + m.first_error);
  return m;
}

}  // namespace lf::bench
