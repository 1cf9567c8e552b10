#include "report.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>

#include "common/file_io.h"
#include "common/histogram.h"

namespace lf::loadgen {

namespace {

std::string number(double v, int decimals = 3) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, v);
  return text;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"') out += '"';
    out += c == '\n' ? ' ' : c;
  }
  return out + "\"";
}

}  // namespace

std::string csv_header() {
  return "clients,width,height,scheme,client,frame,mode,vx,vy,vz,start_ms,render_ms,transfer_ms,"
         "queue_ms,server_ms,total_ms,"
         "bytes,images_fetched,cache_hits,prefetch_hits,reconnects,status,error\n";
}

std::string csv_rows(const RunResult& result) {
  std::ostringstream out;
  for (const FrameRecord& r : result.records) {
    const client::FrameCost& c = r.cost;
    out << result.clients_requested << ',' << result.width << ',' << result.height << ','
        << to_string(result.scheme) << ',' << r.client << ',' << r.frame << ','
        << (result.rooms ? "room" : client::to_string(r.mode)) << ',' << number(r.view.x, 6) << ','
        << number(r.view.y, 6) << ',' << number(r.view.z, 6) << ',' << number(r.start_ms) << ','
        << number(c.render_ms) << ',' << number(c.transfer_ms) << ',' << number(c.queue_ms) << ','
        << number(c.server_ms) << ',' << number(c.total_ms) << ',' << c.bytes << ',' << c.fetched
        << ',' << c.cache_hits << ',' << c.prefetch_hits << ',' << r.reconnects << ','
        << (r.ok        ? "ok"
            : r.spoiled ? "spoiled"
                        : "error")
        << ',' << csv_field(r.error) << '\n';
  }
  return out.str();
}

void write_frames_csv(const std::filesystem::path& file, const std::vector<RunResult>& runs) {
  std::string text = csv_header();
  for (const RunResult& r : runs) text += csv_rows(r);
  write_file_atomic(file, text);
}

Summary summarize(const RunResult& result) {
  Summary s;
  s.mode = result.rooms ? "room" : client::to_string(result.mode);
  s.room_size = result.room_size;
  s.clients = result.clients_connected;
  s.timeouts = result.timeouts;
  s.connect_failures = result.connect_failures;
  s.failed_clients = result.clients_failed;
  s.checksum_errors = result.checksum_errors;
  s.reconnects = result.reconnects;
  s.wall_s = result.wall_s;
  LogHistogram latency;
  std::uint64_t bytes = 0;
  double setup_sum = 0;
  int setups = 0;
  for (const FrameRecord& r : result.records) {
    bytes += r.cost.bytes;
    if (r.reconnects > 0) ++(r.ok ? s.frames_retried : s.frames_lost);
    if (r.spoiled) {
      ++s.spoiled;
      continue;
    }
    if (!r.ok) {
      ++s.errors;
      continue;
    }
    if (r.frame < 0) {
      setup_sum += r.cost.total_ms;
      ++setups;
      continue;
    }
    ++s.frames;
    latency.record(static_cast<std::uint64_t>(r.cost.total_ms * 1000.0 + 0.5));
    s.render_ms += r.cost.render_ms;
    s.transfer_ms += r.cost.transfer_ms;
    s.queue_ms += r.cost.queue_ms;
    s.server_ms += r.cost.server_ms;
    s.total_ms += r.cost.total_ms;
  }
  if (s.frames > 0) {
    const double n = s.frames;
    s.render_ms /= n;
    s.transfer_ms /= n;
    s.queue_ms /= n;
    s.server_ms /= n;
    s.total_ms /= n;
    s.latency_p50_ms = static_cast<double>(latency.percentile(0.50)) / 1000.0;
    s.latency_p90_ms = static_cast<double>(latency.percentile(0.90)) / 1000.0;
    s.latency_p99_ms = static_cast<double>(latency.percentile(0.99)) / 1000.0;
    s.latency_max_ms = static_cast<double>(latency.max()) / 1000.0;
  }
  double fps_sum = 0;
  int fps_clients = 0;
  for (const ClientSpan& span : result.spans) {
    const double seconds = (span.end_ms - span.begin_ms) / 1000.0;
    if (seconds <= 0) continue;
    const double fps = span.frames / seconds;
    fps_sum += fps;
    s.fps_worst = fps_clients == 0 ? fps : std::min(s.fps_worst, fps);
    ++fps_clients;
  }
  if (fps_clients > 0) s.fps_mean = fps_sum / fps_clients;
  if (result.rooms) {
    std::map<int, int> moves;  // by room: the most views any member was due, shown or spoiled
    std::map<int, int> due;
    for (const FrameRecord& r : result.records) {
      if (r.frame >= 0 && (r.ok || r.spoiled)) ++due[r.client];
    }
    for (const auto& [client, n] : due) {
      int& m = moves[client / std::max(1, result.room_size)];
      m = std::max(m, n);
    }
    for (const auto& [room, n] : moves) s.room_moves += n;
  }
  if (result.wall_s > 0) s.mb_per_s = static_cast<double>(bytes) / result.wall_s / 1e6;
  const auto& c = result.cache;
  if (c.hits + c.misses > 0)
    s.cache_hit_rate = static_cast<double>(c.hits) / static_cast<double>(c.hits + c.misses);
  s.prefetch_used = c.prefetch_used;
  s.prefetch_wasted = c.prefetch_wasted;
  if (setups > 0) s.setup_ms = setup_sum / setups;
  s.have_server_stats = result.have_server_stats;
  if (result.have_server_stats) {
    const protocol::Stats& a = result.server_before;
    const protocol::Stats& b = result.server_after;
    s.server_renders = b.renders - a.renders;
    s.server_image_parts = b.image_parts - a.image_parts;
    s.server_mb_out = static_cast<double>(b.bytes_out - a.bytes_out) / 1e6;
    s.server_queue_p50_ms = b.queue_p50_us / 1000.0;
    s.server_queue_p99_ms = b.queue_p99_us / 1000.0;
    const std::uint64_t hits = b.cache_hits - a.cache_hits,
                        misses = b.cache_misses - a.cache_misses;
    if (hits + misses > 0)
      s.server_cache_hit_rate = static_cast<double>(hits) / static_cast<double>(hits + misses);
  }
  return s;
}

void write_summary_csv(const std::filesystem::path& file, const std::vector<Summary>& summaries) {
  std::ostringstream out;
  out << "mode,clients,frames,errors,timeouts,connect_failures,wall_s,fps_mean,fps_worst,latency_"
         "p50_ms,latency_p90_ms,"
         "latency_p99_ms,latency_max_ms,render_ms,transfer_ms,queue_ms,server_ms,total_ms,mb_per_s,"
         "cache_hit_rate,"
         "prefetch_used,prefetch_wasted,setup_ms,server_renders,server_image_parts,server_mb_out,"
         "server_queue_p50_ms,"
         "server_queue_p99_ms,server_cache_hit_rate,failed_clients,checksum_errors,reconnects,"
         "frames_lost,"
         "frames_retried,room_size,room_moves,spoiled\n";
  for (const Summary& s : summaries) {
    out << s.mode << ',' << s.clients << ',' << s.frames << ',' << s.errors << ',' << s.timeouts
        << ',' << s.connect_failures << ',' << number(s.wall_s) << ',' << number(s.fps_mean) << ','
        << number(s.fps_worst) << ',' << number(s.latency_p50_ms) << ',' << number(s.latency_p90_ms)
        << ',' << number(s.latency_p99_ms) << ',' << number(s.latency_max_ms) << ','
        << number(s.render_ms) << ',' << number(s.transfer_ms) << ',' << number(s.queue_ms) << ','
        << number(s.server_ms) << ',' << number(s.total_ms) << ',' << number(s.mb_per_s) << ','
        << number(s.cache_hit_rate, 4) << ',' << s.prefetch_used << ',' << s.prefetch_wasted << ','
        << number(s.setup_ms) << ',';
    if (s.have_server_stats) {
      out << s.server_renders << ',' << s.server_image_parts << ',' << number(s.server_mb_out)
          << ',' << number(s.server_queue_p50_ms) << ',' << number(s.server_queue_p99_ms) << ','
          << number(s.server_cache_hit_rate, 4);
    } else {
      out << ",,,,,";  // unavailable: empty, not zeros
    }
    out << ',' << s.failed_clients << ',' << s.checksum_errors << ',' << s.reconnects << ','
        << s.frames_lost << ',' << s.frames_retried << ',' << s.room_size << ',' << s.room_moves
        << ',' << s.spoiled << '\n';
  }
  write_file_atomic(file, out.str());
}

std::string summary_table(const std::vector<Summary>& summaries) {
  std::ostringstream out;
  char line[512];
  std::snprintf(line, sizeof line,
                "%-9s %7s %7s %6s  %8s %8s  %8s %8s %8s %8s  %8s %8s %8s %8s  %8s %7s\n", "mode",
                "clients", "frames", "errors", "fps/cl", "worst", "p50 ms", "p90 ms", "p99 ms",
                "max ms", "render", "transfer", "queue", "server", "MB/s", "hits");
  out << line;
  for (const Summary& s : summaries) {
    const std::string hits = s.cache_hit_rate < 0 ? "-" : number(100 * s.cache_hit_rate, 1) + "%";
    std::snprintf(line, sizeof line,
                  "%-9s %7d %7d %6d  %8.2f %8.2f  %8.2f %8.2f %8.2f %8.2f  %8.2f %8.2f %8.2f %8.2f "
                  " %8.2f %7s\n",
                  s.mode.c_str(), s.clients, s.frames, s.errors, s.fps_mean, s.fps_worst,
                  s.latency_p50_ms, s.latency_p90_ms, s.latency_p99_ms, s.latency_max_ms,
                  s.render_ms, s.transfer_ms, s.queue_ms, s.server_ms, s.mb_per_s, hits.c_str());
    out << line;
  }
  out << "(fps/cl: frames per second per client, mean and worst; latency percentiles of the frame "
         "time; render,\n"
         " transfer, queue, server: mean ms per frame; MB/s received by all clients; hits: client "
         "cache hit rate)\n";
  for (const Summary& s : summaries) {
    if (s.room_size > 0) {
      out << s.mode << ": rooms of " << s.room_size << " members, " << s.room_moves
          << " moves; fan-out (move to display) p50 " << number(s.latency_p50_ms, 2) << " ms, p99 "
          << number(s.latency_p99_ms, 2) << " ms, max " << number(s.latency_max_ms, 2) << " ms; "
          << s.spoiled << " views spoiled\n";
    }
    if (s.setup_ms > 0)
      out << s.mode << ": the whole-dataset download took " << number(s.setup_ms, 1)
          << " ms per client\n";
    if (s.prefetch_used + s.prefetch_wasted > 0) {
      out << s.mode << ": prefetched tiles used " << s.prefetch_used << ", wasted "
          << s.prefetch_wasted << "\n";
    }
    if (!s.have_server_stats) {
      out << s.mode << ": server: unavailable (GET_STATS before or after the run got no answer)\n";
    } else {
      std::snprintf(
          line, sizeof line,
          "%s: server: %llu renders, %llu image parts, %.2f MB out, queue p50 %.2f ms p99 "
          "%.2f ms (since start)%s\n",
          s.mode.c_str(), static_cast<unsigned long long>(s.server_renders),
          static_cast<unsigned long long>(s.server_image_parts), s.server_mb_out,
          s.server_queue_p50_ms, s.server_queue_p99_ms,
          s.server_cache_hit_rate < 0
              ? ""
              : (", cache hit " + number(100 * s.server_cache_hit_rate, 1) + "%").c_str());
      out << line;
    }
    if (s.reconnects > 0) {
      out << s.mode << ": " << s.reconnects
          << " reconnects; frames under way during one: " << s.frames_retried << " completed late, "
          << s.frames_lost << " lost\n";
    }
    if (s.errors > 0 || s.connect_failures > 0 || s.failed_clients > 0) {
      out << s.mode << ": " << s.errors << " failed frames (" << s.timeouts << " timeouts, "
          << s.checksum_errors << " checksum errors), " << s.connect_failures
          << " connection failures, " << s.failed_clients << " clients failed for good\n";
    }
  }
  return out.str();
}

}  // namespace lf::loadgen
