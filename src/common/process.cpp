#include "common/process.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <thread>

#include "common/error.h"
#include "common/file_io.h"

namespace lf {

namespace fs = std::filesystem;

namespace {

double seconds(const timeval& t) {
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_usec) * 1e-6;
}

CpuTime from_ticks(const ProcStat& s) {
  static const double tick = 1.0 / static_cast<double>(::sysconf(_SC_CLK_TCK));
  return {static_cast<double>(s.utime_ticks) * tick, static_cast<double>(s.stime_ticks) * tick};
}

ProcStat read_stat(pid_t pid) {
  const fs::path path = fs::path("/proc") / std::to_string(pid) / "stat";
  // Read to its end: /proc files have no size to go by.
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (text.empty())
    throw Error("process " + std::to_string(pid) + " is gone (no " + path.string() + ")");
  return parse_proc_stat(text);
}

}  // namespace

ProcStat parse_proc_stat(std::string_view text) {
  // pid (comm) state ppid pgrp session tty_nr tpgid flags minflt cminflt majflt cmajflt utime stime
  // ...
  const auto open = text.find('('), close = text.rfind(')');
  if (open == std::string_view::npos || close == std::string_view::npos || close < open) {
    throw Error("not a /proc stat line: no parenthesised command");
  }
  ProcStat s;
  const auto number = [&](std::string_view field, auto& out) {
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), out);
    if (ec != std::errc() || end != field.data() + field.size())
      throw Error("not a /proc stat line: bad field '" + std::string(field) + "'");
  };
  number(text.substr(0, text.find(' ')), s.pid);
  // Fields after the command, numbered from 3 (state).
  std::vector<std::string_view> fields;
  std::size_t at = close + 1;
  while (at < text.size() && fields.size() < 13) {
    while (at < text.size() && (text[at] == ' ' || text[at] == '\n')) ++at;
    const std::size_t end = std::min(text.find_first_of(" \n", at), text.size());
    if (end > at) fields.push_back(text.substr(at, end - at));
    at = end;
  }
  if (fields.size() < 13) throw Error("not a /proc stat line: too few fields");
  number(fields[1], s.ppid);          // field 4
  number(fields[11], s.utime_ticks);  // field 14
  number(fields[12], s.stime_ticks);  // field 15
  return s;
}

CpuTime process_cpu(pid_t pid) {
  return from_ticks(read_stat(pid));
}

namespace {

// The stat lines of a process's living children.
std::vector<ProcStat> children_stats(pid_t pid) {
  std::vector<ProcStat> children;
  std::error_code ec;
  for (const fs::directory_entry& entry : fs::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    try {
      const ProcStat s = read_stat(static_cast<pid_t>(std::stol(name)));
      if (s.ppid == pid) children.push_back(s);
    } catch (const Error&) {
      // It exited while we looked: it is no longer a living child.
    }
  }
  return children;
}

}  // namespace

CpuTime process_tree_cpu(pid_t pid) {
  CpuTime total = process_cpu(pid);
  for (const ProcStat& s : children_stats(pid)) total = total + from_ticks(s);
  return total;
}

std::vector<pid_t> child_processes(pid_t pid) {
  std::vector<pid_t> pids;
  for (const ProcStat& s : children_stats(pid)) pids.push_back(static_cast<pid_t>(s.pid));
  return pids;
}

CpuTime self_cpu() {
  rusage usage{};
  ::getrusage(RUSAGE_SELF, &usage);
  return {seconds(usage.ru_utime), seconds(usage.ru_stime)};
}

fs::path find_program(const std::string& name, const std::vector<fs::path>& extra_dirs) {
  if (name.find('/') != std::string::npos)
    return ::access(name.c_str(), X_OK) == 0 ? fs::path(name) : fs::path();
  std::vector<fs::path> dirs;
  if (const char* path = std::getenv("PATH")) {
    std::string_view rest(path);
    while (!rest.empty()) {
      const std::size_t colon = std::min(rest.find(':'), rest.size());
      if (colon > 0) dirs.emplace_back(std::string(rest.substr(0, colon)));
      rest.remove_prefix(std::min(colon + 1, rest.size()));
    }
  }
  dirs.insert(dirs.end(), extra_dirs.begin(), extra_dirs.end());
  for (const fs::path& dir : dirs) {
    const fs::path candidate = dir / name;
    std::error_code ec;
    if (fs::is_regular_file(candidate, ec) && ::access(candidate.c_str(), X_OK) == 0)
      return candidate;
  }
  return {};
}

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const fs::path& log) : log_(log) {
  if (argv.empty()) throw Error("no program to start");
  // Everything the child needs is prepared before fork: after it, only async-signal-safe calls.
  std::vector<std::string> args = argv;
  std::vector<char*> cargs;
  for (std::string& a : args) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  const std::string log_name = log.string();
  pid_ = ::fork();
  if (pid_ < 0) throw Error("cannot start " + argv[0] + ": " + std::strerror(errno));
  if (pid_ == 0) {
    const int fd = ::open(log_name.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    const int null = ::open("/dev/null", O_RDONLY);
    if (null >= 0) ::dup2(null, 0);
    ::close_range(3, ~0u, 0);  // sockets and files of the benchmark stay with it
    ::execv(cargs[0], cargs.data());
    ::_exit(127);
  }
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    wait();
  }
}

std::string ChildProcess::log() const {
  std::error_code ec;
  return fs::exists(log_, ec) ? read_text_file(log_) : std::string();
}

void ChildProcess::reaped(int status, const rusage& usage) {
  pid_ = -1;
  status_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  final_cpu_ = {seconds(usage.ru_utime), seconds(usage.ru_stime)};
}

bool ChildProcess::running() {
  if (pid_ <= 0) return false;
  int status = 0;
  rusage usage{};
  if (::wait4(pid_, &status, WNOHANG, &usage) == pid_) {
    reaped(status, usage);
    return false;
  }
  return true;
}

int ChildProcess::wait() {
  if (pid_ <= 0) return status_;
  int status = 0;
  rusage usage{};
  while (::wait4(pid_, &status, 0, &usage) < 0) {
    if (errno != EINTR) {
      pid_ = -1;
      return status_ = -1;
    }
  }
  reaped(status, usage);
  return status_;
}

int ChildProcess::stop(int signal, double timeout_s) {
  if (pid_ <= 0) return status_;
  ::kill(pid_, signal);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (running()) {
    if (std::chrono::steady_clock::now() >= deadline) {
      ::kill(pid_, SIGKILL);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return wait();
}

std::uint16_t free_loopback_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw Error(std::string("socket: ") + std::strerror(errno));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof addr;
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &length) == 0;
  const int error = errno;
  ::close(fd);
  if (!ok) throw Error(std::string("binding a loopback port: ") + std::strerror(error));
  return ntohs(addr.sin_port);
}

}  // namespace lf
