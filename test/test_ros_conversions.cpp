// Message conversion and ROS parameter plumbing, without roscore: every image encoding the
// nodelet and the scorer accept, compressed images, camera_info checks, the interface options
// in config/wide_baseline_stereo.yaml, and the dynamic_reconfigure mapping.
#include "cloud_conversions.h"
#include "image_conversions.h"
#include "ros_parameters.h"
#include "wide_baseline_stereo/stereo/pipeline/frame_buffer.h"
#include "wide_baseline_stereo/stereo/pipeline/pair_pipeline.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include <cmath>
#include <cstring>

namespace wbs = wide_baseline_stereo;
namespace enc = sensor_msgs::image_encodings;

namespace {

sensor_msgs::Image Raw(const cv::Mat& mat, const std::string& encoding) {
  sensor_msgs::Image image;
  image.width = mat.cols;
  image.height = mat.rows;
  image.encoding = encoding;
  image.step = static_cast<uint32_t>(mat.cols * mat.elemSize());
  image.data.assign(mat.datastart, mat.dataend);
  return image;
}

cv::Mat Gradient() {
  cv::Mat gray(32, 48, CV_8UC1);
  for (int v = 0; v < gray.rows; ++v) {
    for (int u = 0; u < gray.cols; ++u) gray.at<uint8_t>(v, u) = static_cast<uint8_t>(4 * u + v);
  }
  return gray;
}

}  // namespace

TEST(ImageConversion, EveryAcceptedEncodingGivesTheSameGray) {
  const cv::Mat gray = Gradient();
  cv::Mat out;
  std::string error;
  auto expect_close = [&](const sensor_msgs::Image& image, double tolerance) {
    ASSERT_TRUE(wbs::ImageToGray8(image, &out, &error)) << image.encoding << ": " << error;
    ASSERT_EQ(out.size(), gray.size());
    EXPECT_LE(cv::norm(out, gray, cv::NORM_INF), tolerance) << image.encoding;
  };
  expect_close(Raw(gray, enc::MONO8), 0);
  cv::Mat bgr, rgb;
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
  cv::cvtColor(gray, rgb, cv::COLOR_GRAY2RGB);
  expect_close(Raw(bgr, enc::BGR8), 1);
  expect_close(Raw(rgb, enc::RGB8), 1);
  cv::Mat wide;
  gray.convertTo(wide, CV_16U, 256.0);
  expect_close(Raw(wide, enc::MONO16), 0);
  cv::Mat unit;
  gray.convertTo(unit, CV_32F, 1.0 / 255.0);
  expect_close(Raw(unit, enc::TYPE_32FC1), 1);
  // A uniform grey Bayer mosaic demosaics to the same grey, whatever the pattern.
  const cv::Mat flat(32, 48, CV_8UC1, cv::Scalar(90));
  for (const char* bayer : {"bayer_rggb8", "bayer_bggr8", "bayer_gbrg8", "bayer_grbg8"}) {
    ASSERT_TRUE(wbs::ImageToGray8(Raw(flat, bayer), &out, &error)) << bayer << ": " << error;
    EXPECT_LE(cv::norm(out, flat, cv::NORM_INF), 1) << bayer;
  }
}

TEST(ImageConversion, PaddedBigEndianRowsKeepOneChannel) {
  // The input fuzzing found: cv_bridge gave two channels for a 2x2 big-endian mono16 image
  // with 6-byte rows (and four for a padded 32FC1). Our copy honours step and byte order.
  sensor_msgs::Image image;
  image.width = 2;
  image.height = 2;
  image.encoding = enc::MONO16;
  image.is_bigendian = 1;
  image.step = 6;
  image.data = {0x10, 0x00, 0x20, 0x00, 0xff, 0xff, 0x30, 0x00, 0x40, 0x00, 0xff, 0xff};
  cv::Mat out;
  std::string error;
  ASSERT_TRUE(wbs::ImageToGray8(image, &out, &error)) << error;
  ASSERT_EQ(out.type(), CV_8UC1);
  EXPECT_EQ(out.at<uint8_t>(0, 0), 0x10);
  EXPECT_EQ(out.at<uint8_t>(1, 1), 0x40);
  image.encoding = enc::TYPE_32FC1;
  image.width = 1;
  image.step = 6;
  image.is_bigendian = 0;
  const float values[2] = {0.5f, 1.0f};
  image.data.assign(12, 0);
  std::memcpy(image.data.data(), &values[0], 4);
  std::memcpy(image.data.data() + 6, &values[1], 4);
  ASSERT_TRUE(wbs::ImageToGray8(image, &out, &error)) << error;
  ASSERT_EQ(out.type(), CV_8UC1);
  EXPECT_EQ(out.at<uint8_t>(0, 0), 128);
  EXPECT_EQ(out.at<uint8_t>(1, 0), 255);
}

TEST(ImageConversion, BadImagesAreRefusedWithTheReason) {
  cv::Mat out;
  std::string error;
  sensor_msgs::Image image = Raw(Gradient(), "yuv422");
  EXPECT_FALSE(wbs::ImageToGray8(image, &out, &error));
  EXPECT_NE(error.find("unsupported encoding 'yuv422'"), std::string::npos);
  image = Raw(Gradient(), enc::MONO8);
  image.data.resize(image.data.size() / 2);
  EXPECT_FALSE(wbs::ImageToGray8(image, &out, &error));
  EXPECT_NE(error.find("payload"), std::string::npos) << error;
  cv::Mat infinite(4, 4, CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  EXPECT_FALSE(wbs::ImageToGray8(Raw(infinite, enc::TYPE_32FC1), &out, &error));
  EXPECT_NE(error.find("infinite"), std::string::npos);
}

TEST(ImageConversion, CompressedImagesDecodeOrSayWhyNot) {
  const cv::Mat gray = Gradient();
  sensor_msgs::CompressedImage compressed;
  compressed.format = "png";
  cv::imencode(".png", gray, compressed.data);
  cv::Mat out;
  std::string error;
  ASSERT_TRUE(wbs::CompressedToGray8(compressed, &out, &error)) << error;
  EXPECT_EQ(cv::norm(out, gray, cv::NORM_INF), 0);
  compressed.format = "jpeg";
  cv::imencode(".jpg", gray, compressed.data);
  ASSERT_TRUE(wbs::CompressedToGray8(compressed, &out, &error)) << error;
  EXPECT_LE(cv::norm(out, gray, cv::NORM_L1) / gray.total(), 3.0);
  compressed.data.resize(compressed.data.size() / 3);  // a truncated JPEG
  EXPECT_FALSE(wbs::CompressedToGray8(compressed, &out, &error) && out.size() == gray.size());
  // Bytes of another format never reach OpenCV's other decoders: the fuzzer found a DICOM
  // input that makes Debian's GDCM decoder abort the process.
  const std::string dicom = std::string(128, '\xff') + "DICM";
  compressed.data.assign(dicom.begin(), dicom.end());
  EXPECT_FALSE(wbs::CompressedToGray8(compressed, &out, &error));
  EXPECT_NE(error.find("neither JPEG nor PNG"), std::string::npos);
  // The fuzzer's second find: "\x89PNG" and then not the rest of the signature, with "DICM" at
  // byte 128, reached the DICOM decoder, which aborted.
  std::string half_png = "\x89PNG" + std::string(124, '\xff') + "DICM" + std::string(16, '\0');
  compressed.data.assign(half_png.begin(), half_png.end());
  EXPECT_FALSE(wbs::CompressedToGray8(compressed, &out, &error));
  EXPECT_NE(error.find("neither JPEG nor PNG"), std::string::npos);
  compressed.data.clear();
  EXPECT_FALSE(wbs::CompressedToGray8(compressed, &out, &error));
}

TEST(CameraInfoCheck, ZeroKWrongModelAndCoefficientsAreNamed) {
  sensor_msgs::CameraInfo info;
  info.width = 640;
  info.height = 480;
  info.K = {500, 0, 319.5, 0, 500, 239.5, 0, 0, 1};
  wbs::PinholeCamera camera;
  std::vector<double> distortion;
  std::string error;
  EXPECT_TRUE(wbs::CameraFromInfo(info, &camera, &distortion, &error)) << error;  // no model: none
  EXPECT_TRUE(distortion.empty());
  info.distortion_model = "plumb_bob";
  info.D = {0.1, -0.01, 0, 0, 0};
  ASSERT_TRUE(wbs::CameraFromInfo(info, &camera, &distortion, &error)) << error;
  EXPECT_EQ(distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(camera.cx, 319.5);
  info.D = {0.1, 0.2};
  EXPECT_FALSE(wbs::CameraFromInfo(info, &camera, &distortion, &error));
  EXPECT_NE(error.find("2 distortion coefficients"), std::string::npos);
  info.D = {0, 0, 0, 0, 0};
  info.distortion_model = "equidistant";
  EXPECT_FALSE(wbs::CameraFromInfo(info, &camera, &distortion, &error));
  EXPECT_NE(error.find("equidistant"), std::string::npos);
  info.distortion_model = "plumb_bob";
  info.K = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_FALSE(wbs::CameraFromInfo(info, &camera, &distortion, &error));
  EXPECT_NE(error.find("not calibrated"), std::string::npos);
  info.K = {500, 0, 319.5, 0, 500, 239.5, 0, 0, 1};
  info.width = 0;
  EXPECT_FALSE(wbs::CameraFromInfo(info, &camera, &distortion, &error));
  EXPECT_NE(error.find("size 0x480"), std::string::npos);
}

TEST(NodeParameters, ConfigYamlMirrorsTheInterfaceDefaults) {
  const std::string path = std::string(WBS_CONFIG_DIR) + "/wide_baseline_stereo.yaml";
  wbs::NodeInterfaceOptions from_yaml, defaults;
  ASSERT_EQ(wbs::LoadYamlSections(path, {{"", from_yaml.Fields()}}), "");
  EXPECT_EQ(wbs::OptionFieldValues(from_yaml.Fields()), wbs::OptionFieldValues(defaults.Fields()));
  EXPECT_EQ(defaults.Check(), "");
  from_yaml.odom_source = "gps";
  EXPECT_NE(from_yaml.Check().find("odom_source"), std::string::npos);
  defaults.retained_heap_mib = 4096;  // mallopt takes an int of bytes
  EXPECT_NE(defaults.Check().find("retained_heap_mib"), std::string::npos);
}

TEST(NodeParameters, ReconfigureNamesMapOntoTheOptionTables) {
  wbs::PairPipelineOptions pipeline;
  wbs::FrameBufferOptions buffer;
  std::vector<wbs::OptionField> fields = pipeline.Fields();
  for (const wbs::OptionField& field : wbs::FlattenSections({{"buffer", buffer.Fields()}})) fields.push_back(field);
  dynamic_reconfigure::Config config;
  dynamic_reconfigure::DoubleParameter strength;
  strength.name = "forstner_min_strength";
  strength.value = 2.5;
  config.doubles.push_back(strength);
  dynamic_reconfigure::StrParameter algorithm;
  algorithm.name = "dense_algorithm";
  algorithm.value = "sgbm";
  config.strs.push_back(algorithm);
  dynamic_reconfigure::BoolParameter check;
  check.name = "dense_left_right_check";
  check.value = true;
  config.bools.push_back(check);
  dynamic_reconfigure::DoubleParameter baseline;
  baseline.name = "buffer_min_baseline_m";
  baseline.value = 2.0;
  config.doubles.push_back(baseline);
  ASSERT_EQ(wbs::ApplyReconfigure(config, fields), "");
  EXPECT_DOUBLE_EQ(pipeline.motion.forstner.min_strength, 2.5);
  EXPECT_EQ(pipeline.dense.algorithm, "sgbm");
  EXPECT_TRUE(pipeline.dense.left_right_check);
  EXPECT_DOUBLE_EQ(buffer.min_baseline_m, 2.0);
  // And back: the values of the tables fill a Config.
  pipeline.motion.forstner.min_strength = 7.0;
  wbs::FillReconfigure(fields, &config);
  EXPECT_DOUBLE_EQ(config.doubles[0].value, 7.0);
  dynamic_reconfigure::IntParameter unknown;
  unknown.name = "no_such_thing";
  config.ints.push_back(unknown);
  EXPECT_NE(wbs::ApplyReconfigure(config, fields).find("unknown option"), std::string::npos);
}

// points2 read back (the evaluation, PLY files, the terrain map): a cloud without a field or with
// less data than it claims is refused with the reason, not read out of bounds.
TEST(CloudConversions, ACloudIsReadBackOrRefusedWithTheReason) {
  sensor_msgs::PointCloud2 cloud;
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  modifier.setPointCloud2Fields(6, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32,
                                "z", 1, sensor_msgs::PointField::FLOAT32, "intensity", 1,
                                sensor_msgs::PointField::FLOAT32, "range_std", 1, sensor_msgs::PointField::FLOAT32,
                                "range_std_matching", 1, sensor_msgs::PointField::FLOAT32);
  modifier.resize(3);
  sensor_msgs::PointCloud2Iterator<float> z(cloud, "z"), all(cloud, "range_std"), matching(cloud, "range_std_matching");
  for (int i = 0; i < 3; ++i, ++z, ++all, ++matching) {
    *z = 10.0f + i;
    *all = 0.5f;
    *matching = 0.1f;
  }
  std::vector<wbs::TriangulatedPoint> points;
  std::string error;
  ASSERT_TRUE(wbs::ReadCloudPoints(cloud, &points, &error)) << error;
  ASSERT_EQ(points.size(), 3u);
  EXPECT_FLOAT_EQ(points[2].z, 12.0f);
  EXPECT_FLOAT_EQ(points[1].range_sigma_matching, 0.1f);
  std::vector<wbs::MapPoint> map_points;
  ASSERT_TRUE(wbs::MapPointsFromCloud(cloud, &map_points, &error)) << error;
  EXPECT_EQ(map_points.size(), 3u);

  sensor_msgs::PointCloud2 truncated = cloud;
  truncated.data.resize(truncated.data.size() / 2);
  EXPECT_FALSE(wbs::ReadCloudPoints(truncated, &points, &error));
  EXPECT_NE(error.find("shorter"), std::string::npos) << error;
  EXPECT_TRUE(wbs::CloudPoints(truncated).empty());

  sensor_msgs::PointCloud2 without = cloud;
  without.fields.pop_back();  // range_std_matching: an older recording
  ASSERT_TRUE(wbs::ReadCloudPoints(without, &points, &error)) << error;
  EXPECT_TRUE(std::isnan(points[0].range_sigma_matching));
  EXPECT_FALSE(wbs::MapPointsFromCloud(without, &map_points, &error));
  EXPECT_NE(error.find("range_std_matching"), std::string::npos) << error;
}
