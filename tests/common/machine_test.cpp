#include "common/machine.h"

#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("the processor is named by /proc/cpuinfo's first model name, or is an unknown CPU") {
  CHECK(cpu_model_from_cpuinfo("processor\t: 0\nvendor_id\t: GenuineIntel\n"
                               "model name\t: Intel(R) Xeon(R) CPU @ 2.20GHz\nflags\t\t: fpu\n"
                               "processor\t: 1\nmodel name\t: Another CPU\n") ==
        "Intel(R) Xeon(R) CPU @ 2.20GHz");
  CHECK(cpu_model_from_cpuinfo("processor\t: 0\nBogoMIPS\t: 50.00\nCPU implementer\t: 0x41\n") ==
        "unknown CPU");
  CHECK(cpu_model_from_cpuinfo("") == "unknown CPU");
}

TEST_CASE("this machine is described: its processor, at least one core, a load average") {
  const Machine m = describe_machine();
  CHECK_FALSE(m.cpu_model.empty());
  CHECK(m.cores >= 1);
  CHECK_FALSE(m.load_average.empty());
}

}  // namespace
}  // namespace lf
