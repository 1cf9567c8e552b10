// System calls a server makes per request: strace -c attached to its processes while a load runs,
// its summary read back. The trace slows the server down several times, so a traced load is
// never one whose rate is reported; what it counts per request is.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace lf::bench {

struct SyscallCounts {
  struct Call {
    std::string name;
    std::uint64_t calls = 0;
    std::uint64_t errors = 0;  // calls that failed (for a non-blocking read: EAGAIN, mostly)
  };
  std::vector<Call> calls;  // most frequent first
  std::uint64_t total = 0;
  std::uint64_t total_errors = 0;
};

// strace -c's summary table ("% time  seconds  usecs/call  calls  errors syscall" rows, then a
// total row). Throws lf::Error when the text holds no such table.
SyscallCounts parse_strace_summary(std::string_view text);

// The calls per request, most frequent first, those under 0.01 per request left out:
// "recvfrom 1.00 (0.00 failed), sendmsg 1.00, epoll_wait 0.25".
std::string per_request_text(const SyscallCounts& counts, std::uint64_t requests);

// Runs `load` with `strace` (-c -f: every thread) attached to `pids`, and returns what it counted.
// Its summary is written to `summary`. Throws lf::Error when strace cannot attach.
SyscallCounts count_syscalls(const std::filesystem::path& strace, const std::vector<pid_t>& pids,
                             const std::filesystem::path& summary,
                             const std::function<void()>& load);

}  // namespace lf::bench
