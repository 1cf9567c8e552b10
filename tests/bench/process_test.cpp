#include "lfbench/process.h"

#include <unistd.h>

#include <chrono>

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("/proc stat lines are read past a command holding spaces and parentheses") {
  const bench::ProcStat s = bench::parse_proc_stat(
      "4242 (a (b) c) S 17 4242 4242 0 -1 4194560 120 0 0 0 1234 567 0 0 20 0 3 0 100 1000 10 18446744073709551615\n");
  CHECK(s.pid == 4242);
  CHECK(s.ppid == 17);
  CHECK(s.utime_ticks == 1234);
  CHECK(s.stime_ticks == 567);
  CHECK_THROWS_AS(bench::parse_proc_stat("4242 no parentheses S 1"), Error);
  CHECK_THROWS_AS(bench::parse_proc_stat("4242 (short) S 1 2 3"), Error);
  CHECK_THROWS_AS(bench::parse_proc_stat("4242 (bad) S 1 2 3 4 5 6 7 8 9 10 x 12"), Error);
}

TEST_CASE("a process's CPU time grows with the work it does, and a child's is known when it exits") {
  const bench::CpuTime before = bench::process_cpu(::getpid());
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(150);
  volatile std::uint64_t sink = 0;
  while (std::chrono::steady_clock::now() < until) sink = sink + 1;
  const bench::CpuTime spent = bench::process_cpu(::getpid()) - before;
  CHECK(spent.total_s() > 0.05);
  CHECK(bench::self_cpu().total_s() >= bench::process_cpu(::getpid()).total_s() - 0.05);

  testing::TempDir dir;
  const std::filesystem::path sh = bench::find_program("sh");
  REQUIRE(!sh.empty());
  bench::ChildProcess child({sh.string(), "-c", "i=0; while [ $i -lt 20000 ]; do i=$((i+1)); done; echo done"},
                            dir / "log");
  CHECK(child.wait() == 0);
  CHECK(child.log() == "done\n");
  CHECK(child.final_cpu().total_s() > 0);
  CHECK_FALSE(child.running());

  bench::ChildProcess sleeper({sh.string(), "-c", "exec sleep 30"}, dir / "sleep.log");
  CHECK(sleeper.running());
  CHECK(bench::process_tree_cpu(sleeper.pid()).total_s() >= 0);
  CHECK(sleeper.stop(15, 5) == -1);  // ended by the signal
  CHECK(bench::find_program("no-such-program-here").empty());
  CHECK_THROWS_AS(bench::process_cpu(999999999), Error);  // no such process
}

}  // namespace
}  // namespace lf
