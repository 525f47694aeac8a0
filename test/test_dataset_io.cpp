#include "wide_baseline_stereo/scoring/dataset_io.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace wbs = wide_baseline_stereo;
namespace fs = std::filesystem;

namespace {

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::path(WBS_TEST_OUT) / "dataset_io" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// Expects `action` to throw DatasetError whose message names `file`.
template <typename Action>
void ExpectErrorNaming(Action action, const std::string& file) {
  try {
    action();
    ADD_FAILURE() << "no error for " << file;
  } catch (const wbs::DatasetError& error) {
    EXPECT_NE(std::string(error.what()).find(file), std::string::npos) << error.what();
  }
}

}  // namespace

TEST(Pfm, RoundTripKeepsValuesAndInfinity) {
  const fs::path dir = FreshDir("pfm");
  cv::Mat image(3, 4, CV_32F);
  for (int i = 0; i < 12; ++i) image.at<float>(i / 4, i % 4) = 0.5f * i;
  image.at<float>(1, 2) = std::numeric_limits<float>::infinity();
  wbs::WritePfm((dir / "a.pfm").string(), image);
  const cv::Mat read = wbs::ReadPfm((dir / "a.pfm").string());
  ASSERT_EQ(read.size(), image.size());
  EXPECT_EQ(read.at<float>(0, 1), 0.5f);  // top row first in memory: rows were flipped back
  EXPECT_EQ(read.at<float>(2, 3), 5.5f);
  EXPECT_TRUE(std::isinf(read.at<float>(1, 2)));
}

TEST(Pfm, BigEndianIsSwapped) {
  const fs::path path = FreshDir("pfm_be") / "b.pfm";
  const float value = 3.25f;
  char bytes[4];
  std::memcpy(bytes, &value, 4);
  std::string data = "Pf\n1 1\n1.0\n";
  data += std::string{bytes[3], bytes[2], bytes[1], bytes[0]};
  WriteText(path, data);
  EXPECT_EQ(wbs::ReadPfm(path.string()).at<float>(0, 0), 3.25f);
}

TEST(Pfm, MalformedFilesNameTheFile) {
  const fs::path dir = FreshDir("pfm_bad");
  WriteText(dir / "magic.pfm", "P6\n2 2\n255\n....");
  ExpectErrorNaming([&] { wbs::ReadPfm((dir / "magic.pfm").string()); }, "magic.pfm");
  WriteText(dir / "short.pfm", "Pf\n4 4\n-1.0\n" + std::string(20, '\0'));
  ExpectErrorNaming([&] { wbs::ReadPfm((dir / "short.pfm").string()); }, "short.pfm");
  WriteText(dir / "header.pfm", "Pf\nfour 4\n");
  ExpectErrorNaming([&] { wbs::ReadPfm((dir / "header.pfm").string()); }, "header.pfm");
  WriteText(dir / "empty.pfm", "");
  ExpectErrorNaming([&] { wbs::ReadPfm((dir / "empty.pfm").string()); }, "empty.pfm");
  ExpectErrorNaming([&] { wbs::ReadPfm((dir / "missing.pfm").string()); }, "missing.pfm");
}

TEST(Calib, ToleratesTheReformattedWhitespace) {
  // As uploaded for MiddEval3 trainingQ/Adirondack: stray spaces and a leading blank.
  const std::string text =
      "cam0=[ 1038.018 0 322.037 ; 0 1038.018 243.393 ; 0 0 1 ] \n"
      "cam1=[ 1038.018 0 375.308 ; 0 1038.018 243.393 ; 0 0 1 ]\n doffs= 53.271 \n"
      "baseline= 176.252\n width= 718\nheight= 496\n ndisp= 73\n isint=0\n vmin= 8 \nvmax= 65\n";
  const auto values = wbs::ParseCalibText(text);
  EXPECT_EQ(values.at("doffs"), "53.271");
  EXPECT_EQ(values.at("width"), "718");
  EXPECT_EQ(values.at("vmax"), "65");
  const fs::path path = FreshDir("calib") / "calib.txt";
  WriteText(path, text);
  const wbs::StereoCalibration calibration = wbs::ReadMiddleburyCalib(path.string());
  EXPECT_DOUBLE_EQ(calibration.focal_px, 1038.018);
  EXPECT_DOUBLE_EQ(calibration.cx_right - calibration.cx_left, 53.271);
  EXPECT_DOUBLE_EQ(calibration.baseline_m, 0.176252);
}

TEST(Calib, MalformedCalibNamesFileAndKey) {
  const fs::path dir = FreshDir("calib_bad");
  WriteText(dir / "calib.txt", "cam0=[1 0 2; 0 1 3]\ncam1=[1 0 2; 0 1 3; 0 0 1]\nbaseline=1\n");
  try {
    wbs::ReadMiddleburyCalib((dir / "calib.txt").string());
    ADD_FAILURE();
  } catch (const wbs::DatasetError& error) {
    EXPECT_NE(std::string(error.what()).find("cam0"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("calib.txt"), std::string::npos);
  }
  WriteText(dir / "calib.txt", "cam0=[1 0 2; 0 1 3; 0 0 1]\ncam1=[1 0 2; 0 1 3; 0 0 1]\n");
  ExpectErrorNaming([&] { wbs::ReadMiddleburyCalib((dir / "calib.txt").string()); }, "baseline");
  WriteText(dir / "calib.txt",
            "cam0=[1 0 2; 0 1 3; 0 0 1]\ncam1=[1 0 2; 0 1 3; 0 0 1]\nbaseline=abc\n");
  ExpectErrorNaming([&] { wbs::ReadMiddleburyCalib((dir / "calib.txt").string()); }, "abc");
}

TEST(LoadDataset, BundledMiddlebury2001Fixture) {
  const wbs::DatasetLoad load = wbs::LoadDataset(
      wbs::DatasetFormat::kMiddlebury2003, std::string(WBS_FIXTURES) + "/middlebury2003");
  ASSERT_TRUE(load.errors.empty()) << load.errors.front();
  ASSERT_EQ(load.samples.size(), 2u);
  const wbs::StereoSample& tsukuba = load.samples[0];
  EXPECT_EQ(tsukuba.name, "tsukuba");
  EXPECT_EQ(tsukuba.left.size(), cv::Size(384, 288));
  double low = 0, high = 0;
  cv::minMaxLoc(tsukuba.disparity, &low, &high);
  EXPECT_DOUBLE_EQ(low, 0.0);   // unknown
  EXPECT_DOUBLE_EQ(high, 14.0); // Tsukuba's nearest object, groundtruth.png / 16
  // Canonical mask: only 0 / 128 / 255, with some occluded pixels.
  const cv::Mat& mask = tsukuba.occlusion_mask;
  const int total = mask.rows * mask.cols;
  const int counted = cv::countNonZero(mask == 0) + cv::countNonZero(mask == 128) +
                      cv::countNonZero(mask == 255);
  EXPECT_EQ(counted, total);
  EXPECT_GT(cv::countNonZero(mask == 128), 100);
}

TEST(LoadDataset, KittiLayoutScalesBy256AndKeepsZeroUndefined) {
  const fs::path dir = FreshDir("kitti");
  fs::create_directories(dir / "image_0");
  fs::create_directories(dir / "image_1");
  fs::create_directories(dir / "disp_noc");
  const cv::Mat image(40, 60, CV_8UC1, cv::Scalar(80));
  cv::imwrite((dir / "image_0/000001_10.png").string(), image);
  cv::imwrite((dir / "image_1/000001_10.png").string(), image);
  cv::imwrite((dir / "image_0/000001_11.png").string(), image);  // next frame: not a pair
  cv::Mat disparity(40, 60, CV_16U, cv::Scalar(0));
  disparity.at<uint16_t>(5, 7) = 256 * 12 + 128;  // 12.5 px
  cv::imwrite((dir / "disp_noc/000001_10.png").string(), disparity);
  const wbs::DatasetLoad load = wbs::LoadDataset(wbs::DatasetFormat::kKitti, dir.string());
  ASSERT_TRUE(load.errors.empty());
  ASSERT_EQ(load.samples.size(), 1u);
  EXPECT_EQ(load.samples[0].name, "000001_10");
  EXPECT_FLOAT_EQ(load.samples[0].disparity.at<float>(5, 7), 12.5f);
  EXPECT_FLOAT_EQ(load.samples[0].disparity.at<float>(0, 0), 0.0f);
  // An 8-bit ground truth is malformed for KITTI.
  cv::imwrite((dir / "disp_noc/000001_10.png").string(), image);
  const wbs::DatasetLoad bad = wbs::LoadDataset(wbs::DatasetFormat::kKitti, dir.string());
  ASSERT_EQ(bad.errors.size(), 1u);
  EXPECT_NE(bad.errors[0].find("disp_noc/000001_10.png"), std::string::npos) << bad.errors[0];
}

TEST(LoadDataset, FolderGlobsPairInSortedOrder) {
  const fs::path dir = FreshDir("folder");
  fs::create_directories(dir / "l");
  fs::create_directories(dir / "r");
  fs::create_directories(dir / "gt");
  for (int i = 0; i < 3; ++i) {
    const cv::Mat image(30, 40, CV_8UC1, cv::Scalar(10 * i));
    const std::string name = "f" + std::to_string(i) + ".png";
    cv::imwrite((dir / "l" / name).string(), image);
    cv::imwrite((dir / "r" / name).string(), image);
    cv::imwrite((dir / "gt" / name).string(), cv::Mat(30, 40, CV_8UC1, cv::Scalar(40 + i)));
  }
  wbs::FolderOptions options;
  options.left_glob = "l/*.png";
  options.right_glob = "r/*.png";
  options.gt_glob = "gt/*.png";
  options.gt_scale = 4.0;
  const wbs::DatasetLoad load = wbs::LoadDataset(wbs::DatasetFormat::kFolder, dir.string(), options);
  ASSERT_EQ(load.samples.size(), 3u);
  EXPECT_EQ(load.samples[2].name, "f2");
  EXPECT_FLOAT_EQ(load.samples[2].disparity.at<float>(0, 0), 42.0f / 4.0f);
  // Unequal glob counts are an error that says so.
  options.gt_glob = "gt/f0.png";
  const wbs::DatasetLoad uneven = wbs::LoadDataset(wbs::DatasetFormat::kFolder, dir.string(), options);
  ASSERT_EQ(uneven.errors.size(), 1u);
  EXPECT_NE(uneven.errors[0].find("pair up"), std::string::npos);
  options.left_glob.clear();
  EXPECT_NE(options.Check(), "");
}

TEST(LoadDataset, CorruptImageIsNamedAndOtherScenesStillLoad) {
  const fs::path dir = FreshDir("middlebury_bad");
  for (const char* scene : {"Good", "Broken"}) {
    fs::create_directories(dir / scene);
    cv::imwrite((dir / scene / "im0.png").string(), cv::Mat(20, 30, CV_8UC3, cv::Scalar(1, 2, 3)));
    cv::imwrite((dir / scene / "im1.png").string(), cv::Mat(20, 30, CV_8UC3, cv::Scalar(1, 2, 3)));
  }
  WriteText(dir / "Broken" / "im1.png", "\x89PNG\r\n\x1a\n garbage");
  WriteText(dir / "Broken" / "disp0GT.pfm", "Pf\n30 20\n-1\n");
  const wbs::DatasetLoad load = wbs::LoadDataset(wbs::DatasetFormat::kMiddlebury2014, dir.string());
  ASSERT_EQ(load.samples.size(), 1u);
  EXPECT_EQ(load.samples[0].name, "Good");
  ASSERT_EQ(load.errors.size(), 1u);
  EXPECT_NE(load.errors[0].find("Broken/im1.png"), std::string::npos) << load.errors[0];
  EXPECT_FALSE(wbs::LoadDataset(wbs::DatasetFormat::kMiddlebury2014, "/nonexistent").errors.empty());
}

TEST(LoadDataset, Middlebury2014SizeMismatchWithCalib) {
  const fs::path dir = FreshDir("middlebury_calib") / "Scene";
  fs::create_directories(dir);
  cv::imwrite((dir / "im0.png").string(), cv::Mat(20, 30, CV_8UC3, cv::Scalar(1)));
  cv::imwrite((dir / "im1.png").string(), cv::Mat(20, 30, CV_8UC3, cv::Scalar(1)));
  WriteText(dir / "calib.txt",
            "cam0=[5 0 1; 0 5 1; 0 0 1]\ncam1=[5 0 2; 0 5 1; 0 0 1]\nbaseline=100\nwidth=31\n"
            "height=20\n");
  const wbs::DatasetLoad load =
      wbs::LoadDataset(wbs::DatasetFormat::kMiddlebury2014, dir.parent_path().string());
  ASSERT_EQ(load.errors.size(), 1u);
  EXPECT_NE(load.errors[0].find("calib.txt"), std::string::npos) << load.errors[0];
}
