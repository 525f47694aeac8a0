#pragma once
// sensor_msgs / stereo_msgs <-> cv::Mat for the scorer and the dataset importer. Every function
// validates the message (encoding, size, step, payload length) and says what is wrong.

#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <stereo_msgs/DisparityImage.h>

#include <string>

namespace wide_baseline_stereo {

/// mono8, mono16 (top byte), rgb8, bgr8, rgba8, bgra8, 32FC1 (0..1 or 0..255) and the four
/// bayer_*8 patterns (demosaiced) -> CV_8UC1. Returns false with `error` otherwise.
bool ImageToGray8(const sensor_msgs::Image& image, cv::Mat* gray, std::string* error);

/// JPEG or PNG -> CV_8UC1; false with `error` for other formats or bytes that do not decode.
bool CompressedToGray8(const sensor_msgs::CompressedImage& image, cv::Mat* gray, std::string* error);

/// 32FC1 (or 16UC1 / mono16 in 1/256 px, KITTI style) image -> CV_32F disparity.
bool DisparityImageToMat(const sensor_msgs::Image& image, cv::Mat* disparity, std::string* error);

/// mono8 occlusion mask -> CV_8U.
bool MaskImageToMat(const sensor_msgs::Image& image, cv::Mat* mask, std::string* error);

/// CV_8UC1 -> mono8, CV_8UC3 (BGR) -> bgr8, CV_32FC1 -> 32FC1.
sensor_msgs::Image MatToImage(const cv::Mat& mat, const std_msgs::Header& header);

/// The pinhole camera and plumb_bob distortion of a camera_info, checked: a zero or non-finite
/// K, a size of zero, or a distortion model other than plumb_bob (or none, meaning zero) with
/// its 5 coefficients gives false and `error`.
bool CameraFromInfo(const sensor_msgs::CameraInfo& info, PinholeCamera* camera,
                    std::vector<double>* distortion, std::string* error);

/// Reads a camera_info YAML (camera_calibration_parsers' format) and checks it with
/// CameraFromInfo; "" or what is wrong, naming the file.
std::string ReadCameraInfoYaml(const std::string& path, sensor_msgs::CameraInfo* info,
                               PinholeCamera* camera, std::vector<double>* distortion);

/// The camera_info of a rectified view: K_rectified, no distortion, identity R, and for the
/// right view P's Tx = -f B (as stereo_image_proc expects).
sensor_msgs::CameraInfo RectifiedCameraInfo(const Eigen::Matrix3d& K_rectified, int width, int height,
                                            double baseline_m, bool right, const std_msgs::Header& header);

}  // namespace wide_baseline_stereo
