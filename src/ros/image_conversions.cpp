#include "image_conversions.h"

#include <camera_calibration_parsers/parse.h>
#include <cv_bridge/cv_bridge.h>
#include <sensor_msgs/image_encodings.h>
#include <opencv2/imgproc.hpp>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <map>
#include <cmath>
#include <cstring>
#include <sstream>

namespace wide_baseline_stereo {
namespace enc = sensor_msgs::image_encodings;
namespace {

// The layout checks cv_bridge does not make: a short payload would otherwise be read past its end.
bool CheckLayout(const sensor_msgs::Image& image, int bytes_per_pixel, std::string* error) {
  std::ostringstream out;
  if (image.width == 0 || image.height == 0) {
    out << "empty image (" << image.width << "x" << image.height << ")";
  } else if (image.step < static_cast<uint64_t>(image.width) * bytes_per_pixel) {
    out << "step " << image.step << " is smaller than width " << image.width << " x "
        << bytes_per_pixel << " bytes";
  } else if (image.data.size() < static_cast<uint64_t>(image.step) * image.height) {
    out << "payload is " << image.data.size() << " bytes but step x height is "
        << static_cast<uint64_t>(image.step) * image.height;
  } else {
    return true;
  }
  *error = out.str();
  return false;
}

// Copies the payload (layout checked) into a Mat of `type`, row by row through `step`, and
// swaps bytes of big-endian data. Done here rather than by cv_bridge: fuzzing found cv_bridge
// returning the wrong channel count for padded rows of mono16 and 32FC1.
cv::Mat RawCopy(const sensor_msgs::Image& image, int type) {
  cv::Mat mat(static_cast<int>(image.height), static_cast<int>(image.width), type);
  const size_t row_bytes = static_cast<size_t>(mat.cols) * mat.elemSize();
  const size_t word = mat.elemSize1();
  for (int v = 0; v < mat.rows; ++v) {
    uint8_t* out = mat.ptr<uint8_t>(v);
    std::memcpy(out, image.data.data() + static_cast<size_t>(v) * image.step, row_bytes);
    if (image.is_bigendian && word > 1) {
      for (size_t k = 0; k + word <= row_bytes; k += word) std::reverse(out + k, out + k + word);
    }
  }
  return mat;
}

}  // namespace

bool ImageToGray8(const sensor_msgs::Image& image, cv::Mat* gray, std::string* error) {
  const std::string& e = image.encoding;
  // ROS Bayer names give the top-left 2x2 pattern; OpenCV names the pattern one step in.
  static const std::map<std::string, int> kBayer = {{enc::BAYER_RGGB8, cv::COLOR_BayerBG2GRAY},
                                                    {enc::BAYER_BGGR8, cv::COLOR_BayerRG2GRAY},
                                                    {enc::BAYER_GBRG8, cv::COLOR_BayerGR2GRAY},
                                                    {enc::BAYER_GRBG8, cv::COLOR_BayerGB2GRAY}};
  int bytes = 0;
  if (e == enc::MONO8 || kBayer.count(e)) bytes = 1;
  else if (e == enc::MONO16) bytes = 2;
  else if (e == enc::RGB8 || e == enc::BGR8) bytes = 3;
  else if (e == enc::RGBA8 || e == enc::BGRA8 || e == enc::TYPE_32FC1) bytes = 4;
  else {
    *error = "unsupported encoding '" + e +
             "' (expected mono8, mono16, rgb8, bgr8, rgba8, bgra8, 32FC1 or bayer_*8)";
    return false;
  }
  if (!CheckLayout(image, bytes, error)) return false;
  if (kBayer.count(e)) {
    if (image.width < 2 || image.height < 2) {
      *error = "a Bayer image needs at least 2x2 pixels";
      return false;
    }
    cv::cvtColor(RawCopy(image, CV_8UC1), *gray, kBayer.at(e));
    return true;
  }
  if (e == enc::MONO16) {
    // 16-bit DN to 8 bits by the top byte: fixed, so a frame's gain does not depend on its content.
    RawCopy(image, CV_16UC1).convertTo(*gray, CV_8U, 1.0 / 256.0);
    return true;
  }
  if (e == enc::TYPE_32FC1) {
    // Float intensity: 0..1 when no finite value exceeds 1, else 0..255. NaN becomes 0.
    cv::Mat values = RawCopy(image, CV_32FC1);
    values.setTo(0.0f, ~(values == values));
    double low = 0, high = 0;
    cv::minMaxLoc(values, &low, &high);
    if (!std::isfinite(low) || !std::isfinite(high)) {
      *error = "32FC1 image holds infinite values";
      return false;
    }
    values.convertTo(*gray, CV_8U, high <= 1.0 ? 255.0 : 1.0);
    return true;
  }
  if (e == enc::MONO8) {
    *gray = RawCopy(image, CV_8UC1);
  } else if (e == enc::RGB8 || e == enc::BGR8) {
    cv::cvtColor(RawCopy(image, CV_8UC3), *gray, e == enc::RGB8 ? cv::COLOR_RGB2GRAY : cv::COLOR_BGR2GRAY);
  } else {
    cv::cvtColor(RawCopy(image, CV_8UC4), *gray, e == enc::RGBA8 ? cv::COLOR_RGBA2GRAY : cv::COLOR_BGRA2GRAY);
  }
  return true;
}

bool CompressedToGray8(const sensor_msgs::CompressedImage& image, cv::Mat* gray, std::string* error) {
  if (image.data.empty()) {
    *error = "compressed image is empty";
    return false;
  }
  // Only JPEG and PNG (what compressed image transports send), by the whole signature that
  // OpenCV's own decoder checks. Fuzzing found that OpenCV hands other bytes to further decoders,
  // and Debian's GDCM (DICOM) one aborts the process on a malformed file: "\x89PNG" with the
  // rest of the PNG signature wrong got there too.
  const auto& d = image.data;
  static const uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  const bool jpeg = d.size() >= 3 && d[0] == 0xFF && d[1] == 0xD8 && d[2] == 0xFF;
  const bool png = d.size() >= 8 && std::equal(kPngSignature, kPngSignature + 8, d.begin());
  if (!jpeg && !png) {
    *error = "compressed image (format '" + image.format + "', " + std::to_string(d.size()) +
             " bytes) is neither JPEG nor PNG";
    return false;
  }
  try {
    *gray = cv::imdecode(image.data, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& exception) {
    gray->release();
  }
  if (gray->empty()) {
    *error = "compressed image (format '" + image.format + "', " + std::to_string(image.data.size()) +
             " bytes) does not decode";
    return false;
  }
  return true;
}

bool DisparityImageToMat(const sensor_msgs::Image& image, cv::Mat* disparity, std::string* error) {
  const std::string& e = image.encoding;
  if (e == enc::TYPE_32FC1) {
    if (!CheckLayout(image, 4, error)) return false;
    *disparity = RawCopy(image, CV_32FC1);
    return true;
  }
  if (e == enc::TYPE_16UC1 || e == enc::MONO16) {
    if (!CheckLayout(image, 2, error)) return false;
    RawCopy(image, CV_16UC1).convertTo(*disparity, CV_32F, 1.0 / 256.0);
    return true;
  }
  *error = "unsupported ground-truth encoding '" + e + "' (expected 32FC1, or 16UC1 in 1/256 px)";
  return false;
}

bool MaskImageToMat(const sensor_msgs::Image& image, cv::Mat* mask, std::string* error) {
  if (image.encoding != enc::MONO8 && image.encoding != enc::TYPE_8UC1) {
    *error = "occlusion mask must be mono8, not '" + image.encoding + "'";
    return false;
  }
  if (!CheckLayout(image, 1, error)) return false;
  *mask = RawCopy(image, CV_8UC1);
  return true;
}

sensor_msgs::Image MatToImage(const cv::Mat& mat, const std_msgs::Header& header) {
  std::string encoding;
  switch (mat.type()) {
    case CV_8UC1: encoding = enc::MONO8; break;
    case CV_8UC3: encoding = enc::BGR8; break;
    case CV_32FC1: encoding = enc::TYPE_32FC1; break;
    default: CV_Error(cv::Error::StsUnsupportedFormat, "MatToImage: unsupported cv::Mat type");
  }
  sensor_msgs::Image image;
  cv_bridge::CvImage(header, encoding, mat).toImageMsg(image);
  return image;
}

bool CameraFromInfo(const sensor_msgs::CameraInfo& info, PinholeCamera* camera,
                    std::vector<double>* distortion, std::string* error) {
  std::ostringstream out;
  const bool finite = std::all_of(info.K.begin(), info.K.end(), [](double v) { return std::isfinite(v); });
  if (info.width == 0 || info.height == 0) {
    out << "camera_info has size " << info.width << "x" << info.height;
  } else if (!finite || !(info.K[0] > 0) || !(info.K[4] > 0)) {
    out << "camera_info K has no focal length (fx " << info.K[0] << ", fy " << info.K[4]
        << "): the camera is not calibrated";
  } else if (!info.distortion_model.empty() && info.distortion_model != "plumb_bob" &&
             info.distortion_model != "rational_polynomial") {
    out << "camera_info distortion model '" << info.distortion_model
        << "' is not supported (plumb_bob or rational_polynomial)";
  } else if (!info.distortion_model.empty() && info.D.size() != 5 && info.D.size() != 8 && !info.D.empty()) {
    out << "camera_info has " << info.D.size() << " distortion coefficients (5 or 8 expected)";
  } else if (!std::all_of(info.D.begin(), info.D.end(), [](double v) { return std::isfinite(v); })) {
    out << "camera_info distortion is not finite";
  }
  if (!out.str().empty()) {
    *error = out.str();
    return false;
  }
  camera->fx = info.K[0];
  camera->fy = info.K[4];
  camera->cx = info.K[2];
  camera->cy = info.K[5];
  camera->width = static_cast<int>(info.width);
  camera->height = static_cast<int>(info.height);
  // No model: the images are taken as undistorted.
  *distortion = info.distortion_model.empty() ? std::vector<double>()
                                              : std::vector<double>(info.D.begin(), info.D.end());
  return true;
}

sensor_msgs::CameraInfo RectifiedCameraInfo(const Eigen::Matrix3d& K, int width, int height, double baseline_m,
                                            bool right, const std_msgs::Header& header) {
  sensor_msgs::CameraInfo info;
  info.header = header;
  info.width = static_cast<uint32_t>(width);
  info.height = static_cast<uint32_t>(height);
  info.distortion_model = "plumb_bob";
  info.D = {0, 0, 0, 0, 0};
  info.K = {K(0, 0), 0, K(0, 2), 0, K(1, 1), K(1, 2), 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const double Tx = right ? -K(0, 0) * baseline_m : 0.0;
  info.P = {K(0, 0), 0, K(0, 2), Tx, 0, K(1, 1), K(1, 2), 0, 0, 0, 1, 0};
  return info;
}

std::string ReadCameraInfoYaml(const std::string& path, sensor_msgs::CameraInfo* info,
                               PinholeCamera* camera, std::vector<double>* distortion) {
  std::string name, error;
  if (!camera_calibration_parsers::readCalibration(path, name, *info))
    return path + ": not a camera_info YAML that camera_calibration_parsers can read";
  if (!CameraFromInfo(*info, camera, distortion, &error)) return path + ": " + error;
  return "";
}

}  // namespace wide_baseline_stereo
