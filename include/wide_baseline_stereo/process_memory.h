#pragma once
// Resident memory of this process, for diagnostics and the memory-bound tests.

#include <fstream>
#include <string>

namespace wide_baseline_stereo {

/// A field of /proc/self/status in kB ("VmRSS:", "VmHWM:"), as MiB; 0 where it cannot be read.
inline double StatusMiB(const std::string& field) {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind(field, 0) == 0) return std::stod(line.substr(field.size())) / 1024.0;
  }
  return 0.0;
}

/// Resident memory now, MiB.
inline double ResidentMiB() { return StatusMiB("VmRSS:"); }

/// The peak resident memory of this process so far (its high-water mark), MiB.
inline double PeakResidentMiB() { return StatusMiB("VmHWM:"); }

}  // namespace wide_baseline_stereo
