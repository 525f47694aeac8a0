// PFM bytes -> ParsePfm: either an image of the declared size or a DatasetError.
#include "wide_baseline_stereo/scoring/dataset_io.h"

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const cv::Mat image =
        wide_baseline_stereo::ParsePfm(std::string(reinterpret_cast<const char*>(data), size), "fuzz.pfm");
    if (image.empty() || (image.type() != CV_32FC1 && image.type() != CV_32FC3)) __builtin_trap();
  } catch (const wide_baseline_stereo::DatasetError&) {
  }
  return 0;
}
