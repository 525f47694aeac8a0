#pragma once
// Small statistics shared by the families and the tools.

#include <algorithm>
#include <cmath>
#include <vector>

namespace wide_baseline_stereo {

/// Median of the finite values (the upper one for an even count, as nth_element gives it);
/// NaN where there is none.
inline double Median(std::vector<double> values) {
  values.erase(
      std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }),
      values.end());
  if (values.empty()) return NAN;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

}  // namespace wide_baseline_stereo
