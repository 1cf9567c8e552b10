// Child processes a benchmark starts (servers, load generators) and the CPU time processes use,
// read from /proc, so that a measurement can say what each side spent per request.
#pragma once

#include <sys/resource.h>
#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace lf {

// User and system CPU time, in seconds.
struct CpuTime {
  double user_s = 0;
  double system_s = 0;
  double total_s() const { return user_s + system_s; }
  friend CpuTime operator-(CpuTime a, CpuTime b) {
    return {a.user_s - b.user_s, a.system_s - b.system_s};
  }
  friend CpuTime operator+(CpuTime a, CpuTime b) {
    return {a.user_s + b.user_s, a.system_s + b.system_s};
  }
};

// The fields of /proc/PID/stat a benchmark reads. The command (field 2) is in parentheses and may
// itself hold spaces and parentheses, so the fields after it are found from its last ')'.
struct ProcStat {
  int pid = 0;
  int ppid = 0;
  std::uint64_t utime_ticks = 0;  // all threads, user mode, in clock ticks
  std::uint64_t stime_ticks = 0;  // all threads, kernel mode
};
// Throws lf::Error when the text is not a stat line.
ProcStat parse_proc_stat(std::string_view text);

// CPU time of a running process, all its threads together. Throws lf::Error when it is gone.
CpuTime process_cpu(pid_t pid);
// Of a process and its living children (a master process and its workers).
CpuTime process_tree_cpu(pid_t pid);
// The living children of a process (a master process's workers).
std::vector<pid_t> child_processes(pid_t pid);
// Of the calling process, all its threads (getrusage).
CpuTime self_cpu();

// The path of a program: `name` itself if it holds a slash, else the first executable of that
// name on PATH or in `extra_dirs`; empty if there is none.
std::filesystem::path find_program(const std::string& name,
                                   const std::vector<std::filesystem::path>& extra_dirs = {});

// A loopback TCP port nobody listens on now: bound and released, for a program that must be told
// its port (nginx, HAProxy, chromedriver) and takes it a moment later. Another program may take
// it meanwhile: callers that care retry with another.
std::uint16_t free_loopback_port();

// A program run in the background with its standard output and error into a log file; killed
// (SIGKILL) and reaped by the destructor if still running.
class ChildProcess {
 public:
  // Throws lf::Error if it cannot be started.
  ChildProcess(const std::vector<std::string>& argv, const std::filesystem::path& log);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  const std::filesystem::path& log_path() const { return log_; }
  std::string log() const;
  // False once it has exited (reaping it, and keeping its status and CPU time).
  bool running();
  // Waits for it to exit: its exit code, or -1 if a signal ended it.
  int wait();
  // Sends `signal`, waits up to `timeout_s`, then kills it; returns wait()'s result.
  int stop(int signal, double timeout_s);
  // The CPU time of the process and its reaped children, known once it has exited.
  const CpuTime& final_cpu() const { return final_cpu_; }

 private:
  void reaped(int status, const ::rusage& usage);

  pid_t pid_ = -1;
  std::filesystem::path log_;
  int status_ = 0;
  CpuTime final_cpu_;
};

}  // namespace lf
