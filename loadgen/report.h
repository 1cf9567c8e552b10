// What a run leaves behind: one CSV row per frame, a summary per mode (printed as a table and
// written as CSV) computed from those rows (docs/client.md lists every column).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "run.h"

namespace lf::loadgen {

struct Summary {
  std::string mode;  // "room" for a room run
  int clients = 0;
  int frames = 0;  // successful frames (the local download not counted)
  int errors = 0, timeouts = 0, connect_failures = 0;
  int failed_clients = 0;             // clients that stopped early on an error (failed for good)
  std::uint64_t checksum_errors = 0;  // received parts that failed their CRC-32
  int reconnects = 0;                 // lost connections re-established, over all clients
  int frames_lost = 0;     // failed frames (and downloads) during which a reconnect happened
  int frames_retried = 0;  // successful frames during which a reconnect happened (delayed)
  double wall_s = 0;
  // Per client: its successful frames over its time in the run (RunResult's ClientSpan),
  // mean and minimum over the clients that reached their frames.
  double fps_mean = 0, fps_worst = 0;
  double latency_p50_ms = 0, latency_p90_ms = 0, latency_p99_ms = 0,
         latency_max_ms = 0;  // total_ms, log-bucketed
  double render_ms = 0, transfer_ms = 0, queue_ms = 0, server_ms = 0, total_ms = 0;  // means
  double mb_per_s = 0;  // bytes received by all clients over the wall time, 10^6 bytes per second
  double cache_hit_rate = -1;  // on-demand; -1 when not applicable
  std::uint64_t prefetch_used = 0, prefetch_wasted = 0;
  double setup_ms = 0;  // local: mean download (and decode) time per client
  // The server's own figures over the run (its totals after minus before); unavailable when
  // GET_STATS failed before or after the run.
  bool have_server_stats = false;
  std::uint64_t server_renders = 0, server_image_parts = 0;
  double server_mb_out = 0;
  double server_queue_p50_ms = 0, server_queue_p99_ms = 0;  // since the server started
  double server_cache_hit_rate = -1;
  // A room run: members per room, the moves its controllers made, and the views members never
  // got (spoiled); its frames are the views members were shown, latency from the move.
  int room_size = 0;
  int room_moves = 0;
  int spoiled = 0;
};

Summary summarize(const RunResult& result);

std::string csv_header();
std::string csv_rows(const RunResult& result);
// All runs' rows in one CSV, written atomically.
void write_frames_csv(const std::filesystem::path& file, const std::vector<RunResult>& runs);
void write_summary_csv(const std::filesystem::path& file, const std::vector<Summary>& summaries);
// The fixed-width table a person reads at a glance.
std::string summary_table(const std::vector<Summary>& summaries);

}  // namespace lf::loadgen
