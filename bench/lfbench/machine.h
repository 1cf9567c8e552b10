// The machine a benchmark ran on, as every report states it: processor, cores, load.
#pragma once

#include <string>

namespace lf::bench {

struct Machine {
  std::string cpu_model;  // /proc/cpuinfo's first "model name", or "unknown"
  int cores = 0;          // processors online (what nproc prints)
  std::string load_average;  // /proc/loadavg's 1, 5 and 15 minute figures, or "unknown"
};

Machine describe_machine();

}  // namespace lf::bench
