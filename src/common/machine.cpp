#include "common/machine.h"

#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <iterator>
#include <sstream>

namespace lf {

std::string cpu_model_from_cpuinfo(std::string_view cpuinfo) {
  std::istringstream in{std::string(cpuinfo)};
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) != 0) continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos) break;
    const auto start = line.find_first_not_of(' ', colon + 1);
    return start == std::string::npos ? std::string() : line.substr(start);
  }
  return "unknown CPU";
}

Machine describe_machine() {
  Machine m;
  m.cores = static_cast<int>(std::max(1L, ::sysconf(_SC_NPROCESSORS_ONLN)));
  std::ifstream cpuinfo("/proc/cpuinfo");
  m.cpu_model = cpu_model_from_cpuinfo(
      std::string(std::istreambuf_iterator<char>(cpuinfo), std::istreambuf_iterator<char>()));
  m.load_average = "unknown";
  std::ifstream loadavg("/proc/loadavg");
  std::string one, five, fifteen;
  if (loadavg >> one >> five >> fifteen) m.load_average = one + " " + five + " " + fifteen;
  return m;
}

}  // namespace lf
