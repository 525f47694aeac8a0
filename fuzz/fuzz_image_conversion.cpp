// sensor_msgs Image / CompressedImage fields from the input -> ImageToGray8, DisparityImageToMat,
// MaskImageToMat and CompressedToGray8: a matrix of the declared size, or false with a reason.
#include "image_conversions.h"

#include <cstdint>
#include <cstdio>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* kEncodings[] = {"mono8", "mono16", "rgb8", "bgr8", "rgba8", "bgra8", "32FC1", "16UC1",
                                     "bayer_rggb8", "bayer_bggr8", "bayer_gbrg8", "bayer_grbg8", "yuv422", ""};
  if (size < 8) return 0;
  sensor_msgs::Image image;
  image.encoding = kEncodings[data[0] % (sizeof(kEncodings) / sizeof(kEncodings[0]))];
  image.width = data[1] | ((data[2] & 0x3) << 8);
  image.height = data[3] | ((data[4] & 0x3) << 8);
  image.step = data[5] | (data[6] << 8);
  image.is_bigendian = data[7] & 1;
  image.data.assign(data + 8, data + size);
  cv::Mat out;
  std::string error;
  namespace wbs = wide_baseline_stereo;
  if (wbs::ImageToGray8(image, &out, &error)) {
    if (out.type() != CV_8UC1 || out.cols != static_cast<int>(image.width) || out.rows != static_cast<int>(image.height)) {
      fprintf(stderr, "%s %ux%u -> type %d %dx%d\n", image.encoding.c_str(), image.width, image.height, out.type(),
              out.cols, out.rows);
      __builtin_trap();
    }
  } else if (error.empty()) {
    __builtin_trap();  // a refusal must say why
  }
  wbs::DisparityImageToMat(image, &out, &error);
  wbs::MaskImageToMat(image, &out, &error);
  sensor_msgs::CompressedImage compressed;
  compressed.format = "png";
  compressed.data.assign(data, data + size);
  if (wbs::CompressedToGray8(compressed, &out, &error) && out.type() != CV_8UC1) __builtin_trap();
  return 0;
}
