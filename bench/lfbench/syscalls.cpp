#include "lfbench/syscalls.h"

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "common/error.h"
#include "common/file_io.h"
#include "common/process.h"
#include "lfbench/table.h"

namespace lf::bench {

namespace fs = std::filesystem;

SyscallCounts parse_strace_summary(std::string_view text) {
  SyscallCounts counts;
  std::istringstream in{std::string(text)};
  std::string line;
  bool header = false, total = false;
  while (std::getline(in, line)) {
    if (line.find("% time") != std::string::npos && line.find("syscall") != std::string::npos) {
      header = true;
      continue;
    }
    if (!header || line.empty() || line[0] == '-') continue;
    std::istringstream fields(line);
    std::vector<std::string> f;
    for (std::string w; fields >> w;) f.push_back(w);
    // % time, seconds, usecs/call, calls, [errors,] name.
    if (f.size() != 5 && f.size() != 6) continue;
    SyscallCounts::Call call;
    call.name = f.back();
    try {
      call.calls = std::stoull(f[3]);
      call.errors = f.size() == 6 ? std::stoull(f[4]) : 0;
    } catch (const std::exception&) {
      throw Error("not an strace -c row: " + line);
    }
    if (call.name == "total") {
      counts.total = call.calls;
      counts.total_errors = call.errors;
      total = true;
    } else {
      counts.calls.push_back(call);
    }
  }
  if (!total) throw Error("no strace -c summary in:\n" + std::string(text));
  std::stable_sort(counts.calls.begin(), counts.calls.end(),
                   [](const auto& a, const auto& b) { return a.calls > b.calls; });
  return counts;
}

std::string per_request_text(const SyscallCounts& counts, std::uint64_t requests) {
  const double n = static_cast<double>(std::max<std::uint64_t>(requests, 1));
  std::string text;
  for (const SyscallCounts::Call& c : counts.calls) {
    const double per = static_cast<double>(c.calls) / n;
    if (per < 0.01) continue;
    if (!text.empty()) text += ", ";
    text += c.name + " " + fixed(per, 2);
    if (c.errors > 0) text += " (" + fixed(static_cast<double>(c.errors) / n, 2) + " failed)";
  }
  return text;
}

namespace {

// Whether a process is being traced (its status's TracerPid).
bool traced(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("TracerPid:", 0) == 0) return std::stol(line.substr(10)) != 0;
  }
  return false;
}

}  // namespace

SyscallCounts count_syscalls(const fs::path& strace, const std::vector<pid_t>& pids,
                             const fs::path& summary, const std::function<void()>& load) {
  std::vector<std::string> argv{strace.string(), "-c", "-f", "-q", "-o", summary.string()};
  for (const pid_t pid : pids) argv.insert(argv.end(), {"-p", std::to_string(pid)});
  fs::remove(summary);
  ChildProcess tracer(argv, fs::path(summary).concat(".log"));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!std::all_of(pids.begin(), pids.end(), traced)) {
    if (!tracer.running() || std::chrono::steady_clock::now() > deadline)
      throw Error("strace did not attach (is ptrace allowed here?):\n" + tracer.log());
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // -f attaches the other threads just after the first.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  load();
  // SIGINT: strace detaches and writes its summary.
  tracer.stop(SIGINT, 30);
  return parse_strace_summary(read_text_file(summary));
}

}  // namespace lf::bench
