#include "common/process.h"

#include <unistd.h>

#include <chrono>

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("/proc stat lines are read past a command holding spaces and parentheses") {
  const ProcStat s = parse_proc_stat(
      "4242 (a (b) c) S 17 4242 4242 0 -1 4194560 120 0 0 0 1234 567 0 0 20 0 3 0 100 1000 10 "
      "18446744073709551615\n");
  CHECK(s.pid == 4242);
  CHECK(s.ppid == 17);
  CHECK(s.utime_ticks == 1234);
  CHECK(s.stime_ticks == 567);
  CHECK_THROWS_AS(parse_proc_stat("4242 no parentheses S 1"), Error);
  CHECK_THROWS_AS(parse_proc_stat("4242 (short) S 1 2 3"), Error);
  CHECK_THROWS_AS(parse_proc_stat("4242 (bad) S 1 2 3 4 5 6 7 8 9 10 x 12"), Error);
}

TEST_CASE(
    "a process's CPU time grows with the work it does, and a child's is known when it exits") {
  // Work until getrusage counts 150 ms of CPU time (more than 150 ms of wall time on a busy
  // machine): /proc must have seen most of it.
  const CpuTime before = process_cpu(::getpid());
  const double self_before = self_cpu().total_s();
  volatile std::uint64_t sink = 0;
  while (self_cpu().total_s() - self_before < 0.15) sink = sink + 1;
  const CpuTime spent = process_cpu(::getpid()) - before;
  CHECK(spent.total_s() > 0.05);
  CHECK(self_cpu().total_s() >= process_cpu(::getpid()).total_s() - 0.05);

  testing::TempDir dir;
  const std::filesystem::path sh = find_program("sh");
  REQUIRE(!sh.empty());
  ChildProcess child(
      {sh.string(), "-c", "i=0; while [ $i -lt 20000 ]; do i=$((i+1)); done; echo done"},
      dir / "log");
  CHECK(child.wait() == 0);
  CHECK(child.log() == "done\n");
  CHECK(child.final_cpu().total_s() > 0);
  CHECK_FALSE(child.running());

  // A living process's tree counts its children: a shell waiting for a busy child spends almost
  // nothing itself (the child spins until its parent is gone).
  const std::string busy_child = "sh -c 'while kill -0 $0 2>/dev/null; do :; done' $$";
  ChildProcess parent({sh.string(), "-c", busy_child + " & wait"}, dir / "parent.log");
  CHECK(parent.running());
  double own_s = 0, tree_s = 0;
  const auto child_counted = [&] {
    own_s = process_cpu(parent.pid()).total_s();
    tree_s = process_tree_cpu(parent.pid()).total_s();
    return tree_s > own_s + 0.05;
  };
  CHECK_MESSAGE(testing::wait_until(child_counted, std::chrono::seconds(30)),
                "tree " << tree_s << " s, the parent alone " << own_s << " s");
  CHECK(parent.stop(15, 5) == -1);  // ended by the signal
  CHECK(find_program("no-such-program-here").empty());
  CHECK_THROWS_AS(process_cpu(999999999), Error);  // no such process
}

}  // namespace
}  // namespace lf
