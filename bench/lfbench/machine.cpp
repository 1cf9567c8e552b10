#include "lfbench/machine.h"

#include <unistd.h>

#include <fstream>
#include <sstream>

namespace lf::bench {

Machine describe_machine() {
  Machine m;
  m.cores = static_cast<int>(::sysconf(_SC_NPROCESSORS_ONLN));
  m.cpu_model = "unknown";
  std::ifstream cpuinfo("/proc/cpuinfo");
  for (std::string line; std::getline(cpuinfo, line);) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) m.cpu_model = line.substr(line.find_first_not_of(' ', colon + 1));
      break;
    }
  }
  m.load_average = "unknown";
  std::ifstream loadavg("/proc/loadavg");
  std::string one, five, fifteen;
  if (loadavg >> one >> five >> fifteen) m.load_average = one + " " + five + " " + fifteen;
  return m;
}

}  // namespace lf::bench
