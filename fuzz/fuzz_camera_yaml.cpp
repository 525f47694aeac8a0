// Camera YAML (as camera_calibration_parsers reads it) -> CameraInfo -> CameraFromInfo.
#include "image_conversions.h"

#include <camera_calibration_parsers/parse.h>

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  sensor_msgs::CameraInfo info;
  std::string name;
  try {
    if (!camera_calibration_parsers::parseCalibration(text, "yml", name, info)) return 0;
  } catch (const std::exception&) {
    return 0;  // yaml-cpp's own exceptions: refused, the caller says why
  }
  wide_baseline_stereo::PinholeCamera camera;
  std::vector<double> distortion;
  std::string error;
  if (wide_baseline_stereo::CameraFromInfo(info, &camera, &distortion, &error) &&
      !(camera.fx > 0 && camera.fy > 0 && camera.width > 0 && camera.height > 0)) {
    __builtin_trap();
  }
  return 0;
}
