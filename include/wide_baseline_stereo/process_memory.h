#pragma once
// Resident memory of this process, for diagnostics and the memory-bound tests.

#include <fstream>
#include <string>

namespace wide_baseline_stereo {

/// VmRSS from /proc/self/status, MiB; 0 where it cannot be read.
inline double ResidentMiB() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0.0;
}

}  // namespace wide_baseline_stereo
