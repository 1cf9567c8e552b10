#include "lfbench/syscalls.h"

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

// strace 6.1's -c -f summary of a server's few seconds, as it writes it.
constexpr const char* kSummary = R"(% time     seconds  usecs/call     calls    errors syscall
------ ----------- ----------- --------- --------- ----------------
 61.20    0.612000          12     50000           sendmsg
 30.10    0.301000           3    100000     50000 recvfrom
  8.70    0.087000           7     12500           epoll_wait
  0.00    0.000000           0         3           setsockopt
------ ----------- ----------- --------- --------- ----------------
100.00    1.000000           6    162503     50000 total
)";

TEST_CASE("strace -c's summary: calls and failures by system call, most frequent first") {
  const bench::SyscallCounts c = bench::parse_strace_summary(kSummary);
  CHECK(c.total == 162503);
  CHECK(c.total_errors == 50000);
  REQUIRE(c.calls.size() == 4);
  CHECK(c.calls[0].name == "recvfrom");
  CHECK(c.calls[0].calls == 100000);
  CHECK(c.calls[0].errors == 50000);
  CHECK(c.calls[1].name == "sendmsg");
  CHECK(c.calls[1].errors == 0);
  CHECK(c.calls[3].name == "setsockopt");
  // Per request, the rare ones left out.
  CHECK(bench::per_request_text(c, 50000) ==
        "recvfrom 2.00 (1.00 failed), sendmsg 1.00, epoll_wait 0.25");
}

TEST_CASE("text without strace's summary is refused") {
  CHECK_THROWS_AS(bench::parse_strace_summary("strace: attach: ptrace(PTRACE_SEIZE, 1): "
                                              "Operation not permitted\n"),
                  Error);
}

}  // namespace
}  // namespace lf
