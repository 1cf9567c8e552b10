// The machine a program ran on, as its reports state it: processor, cores, load (from /proc).
// The benchmark's reports and the performance study's describe it the same way.
#pragma once

#include <string>
#include <string_view>

namespace lf {

struct Machine {
  std::string cpu_model;     // /proc/cpuinfo's first "model name", or "unknown CPU"
  int cores = 1;             // processors online (what nproc prints)
  std::string load_average;  // /proc/loadavg's 1, 5 and 15 minute figures, or "unknown"
};

Machine describe_machine();

// The first "model name" of a /proc/cpuinfo text, or "unknown CPU" when it has none (as on
// processors whose kernel does not name them).
std::string cpu_model_from_cpuinfo(std::string_view cpuinfo);

}  // namespace lf
