// calib.txt text -> ParseCalibText and CalibFromText: a calibration or a DatasetError.
#include "wide_baseline_stereo/scoring/dataset_io.h"

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    wide_baseline_stereo::ParseCalibText(text);
    const auto calibration = wide_baseline_stereo::CalibFromText(text, "calib.txt");
    if (!(calibration.focal_px > 0 && calibration.baseline_m > 0)) __builtin_trap();
  } catch (const wide_baseline_stereo::DatasetError&) {
  }
  return 0;
}
