// A process's memory as the kernel reports it, for tests and benchmarks that watch a server:
// a "Vm...:" line of /proc/PID/status (VmRSS: resident now, VmHWM: its peak resident).
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <fstream>
#include <string>

namespace vicx::testing {

// The figure in KiB; -1 when the process or the line is not there.
inline int64_t ProcessStatusKiB(pid_t pid, const std::string& field = "VmRSS:") {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field, 0) != 0) continue;
    std::string digits;
    for (char c : line.substr(field.size())) {
      if (c >= '0' && c <= '9') digits += c;
    }
    return digits.empty() ? -1 : std::stoll(digits);
  }
  return -1;
}

}  // namespace vicx::testing
