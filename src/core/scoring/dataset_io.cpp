#include "wide_baseline_stereo/scoring/dataset_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <glob.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

namespace wide_baseline_stereo {
namespace fs = std::filesystem;
namespace {

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DatasetError(path + ": cannot open");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

bool Exists(const fs::path& path) {
  std::error_code error;
  return fs::exists(path, error);
}

// First existing file among the candidate names in `dir`, or "".
std::string FirstExisting(const fs::path& dir, const std::vector<std::string>& names) {
  for (const std::string& name : names) {
    if (Exists(dir / name)) return (dir / name).string();
  }
  return "";
}

double ParseNumber(const std::string& text, const std::string& path, const std::string& key) {
  try {
    size_t used = 0;
    const double value = std::stod(text, &used);
    if (used != text.size() || !std::isfinite(value)) throw std::invalid_argument(text);
    return value;
  } catch (const std::exception&) {
    throw DatasetError(path + ": '" + key + "' is not a number: '" + text + "'");
  }
}

// "[ f 0 cx ; 0 f cy ; 0 0 1 ]" -> 9 numbers.
std::vector<double> ParseMatrix(const std::string& text, const std::string& path,
                                const std::string& key) {
  std::string body = text;
  std::replace(body.begin(), body.end(), ';', ' ');
  body.erase(std::remove(body.begin(), body.end(), '['), body.end());
  body.erase(std::remove(body.begin(), body.end(), ']'), body.end());
  std::istringstream in(body);
  std::vector<double> values;
  std::string token;
  while (in >> token) values.push_back(ParseNumber(token, path, key));
  if (values.size() != 9) {
    throw DatasetError(path + ": '" + key + "' must be a 3x3 matrix, found " +
                       std::to_string(values.size()) + " numbers");
  }
  return values;
}

std::vector<fs::path> SortedSubdirsContaining(const fs::path& root,
                                             const std::vector<std::string>& any_of_files) {
  std::vector<fs::path> dirs;
  std::error_code error;
  auto has_marker = [&](const fs::path& dir) {
    return std::any_of(any_of_files.begin(), any_of_files.end(),
                       [&](const std::string& name) { return Exists(dir / name); });
  };
  if (has_marker(root)) return {root};
  for (fs::recursive_directory_iterator it(root, error), end; it != end && !error;
       it.increment(error)) {
    if (it->is_directory() && has_marker(it->path())) dirs.push_back(it->path());
  }
  std::sort(dirs.begin(), dirs.end());
  return dirs;
}

void CheckSameSize(const StereoSample& sample, const std::string& where) {
  if (sample.left.size() != sample.right.size()) {
    throw DatasetError(where + ": left and right images differ in size");
  }
  if (!sample.disparity.empty() && sample.disparity.size() != sample.left.size()) {
    throw DatasetError(where + ": ground truth size differs from the left image");
  }
  if (!sample.occlusion_mask.empty() && sample.occlusion_mask.size() != sample.left.size()) {
    throw DatasetError(where + ": occlusion mask size differs from the left image");
  }
}

StereoSample LoadMiddlebury2014Scene(const fs::path& dir) {
  StereoSample sample;
  sample.name = dir.filename().string();
  sample.left = ReadImageFile((dir / "im0.png").string(), cv::IMREAD_COLOR);
  sample.right = ReadImageFile((dir / "im1.png").string(), cv::IMREAD_COLOR);
  const fs::path gt = dir / "disp0GT.pfm";
  if (Exists(gt)) {
    sample.disparity = ReadPfm(gt.string());
    if (sample.disparity.channels() != 1) throw DatasetError(gt.string() + ": expected Pf");
  }
  const fs::path mask = dir / "mask0nocc.png";
  if (Exists(mask)) {
    // MiddEval3 masks already use 255 = visible, 128 = occluded, 0 = no ground truth.
    sample.occlusion_mask = ReadImageFile(mask.string(), cv::IMREAD_GRAYSCALE);
  }
  const fs::path calib = dir / "calib.txt";
  if (Exists(calib)) {
    sample.calibration = ReadMiddleburyCalib(calib.string());
    const auto values = ParseCalibText(ReadText(calib.string()));
    if (values.count("ndisp")) {
      sample.disparity_range = static_cast<int>(ParseNumber(values.at("ndisp"), calib, "ndisp"));
    }
    if (values.count("width") && values.count("height")) {
      const int width = static_cast<int>(ParseNumber(values.at("width"), calib, "width"));
      const int height = static_cast<int>(ParseNumber(values.at("height"), calib, "height"));
      if (width != sample.left.cols || height != sample.left.rows) {
        throw DatasetError(calib.string() + ": width/height " + std::to_string(width) + "x" +
                           std::to_string(height) + " differ from im0.png");
      }
    }
  }
  CheckSameSize(sample, dir.string());
  return sample;
}

StereoSample LoadMiddlebury2003Scene(const fs::path& dir) {
  StereoSample sample;
  sample.name = dir.filename().string();
  const std::string left = FirstExisting(dir, {"imL.png", "im2.png", "im2.ppm"});
  const std::string right = FirstExisting(dir, {"imR.png", "im6.png", "im6.ppm"});
  if (left.empty() || right.empty()) throw DatasetError(dir.string() + ": no imL/imR or im2/im6");
  sample.left = ReadImageFile(left, cv::IMREAD_COLOR);
  sample.right = ReadImageFile(right, cv::IMREAD_COLOR);
  const std::string gt = FirstExisting(dir, {"groundtruth.png", "disp2.png", "disp2.pgm"});
  if (!gt.empty()) {
    // Disparity = value / scale, 0 = unknown; the scale is line 1 of info.txt (default 4,
    // the 2003 convention).
    double scale = 4.0;
    const fs::path info = dir / "info.txt";
    if (Exists(info)) {
      std::istringstream in(ReadText(info.string()));
      std::string first;
      if (!(in >> first)) throw DatasetError(info.string() + ": empty, expected the GT scale");
      scale = ParseNumber(first, info.string(), "scale");
      if (!(scale > 0)) throw DatasetError(info.string() + ": GT scale must be > 0");
      std::string second;
      if (in >> second) {
        sample.disparity_range = static_cast<int>(ParseNumber(second, info.string(), "max disparity"));
      }
    }
    const cv::Mat raw = ReadImageFile(gt, cv::IMREAD_GRAYSCALE);
    raw.convertTo(sample.disparity, CV_32F, 1.0 / scale);
  }
  const std::string nonocc = FirstExisting(dir, {"nonocc.png"});
  if (!nonocc.empty()) {
    const cv::Mat visible = ReadImageFile(nonocc, cv::IMREAD_GRAYSCALE) > 127;
    const std::string all = FirstExisting(dir, {"all.png"});
    cv::Mat has_truth = all.empty() ? cv::Mat(visible.size(), CV_8U, cv::Scalar(255))
                                    : (ReadImageFile(all, cv::IMREAD_GRAYSCALE) > 127);
    if (has_truth.size() != visible.size()) throw DatasetError(all + ": size differs from nonocc");
    sample.occlusion_mask = cv::Mat(visible.size(), CV_8U, cv::Scalar(kMaskUnknown));
    sample.occlusion_mask.setTo(kMaskOccluded, has_truth & ~visible);
    sample.occlusion_mask.setTo(kMaskVisible, visible);
  }
  CheckSameSize(sample, dir.string());
  return sample;
}

cv::Mat ReadKittiDisparity(const std::string& path) {
  const cv::Mat raw = ReadImageFile(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  if (raw.depth() != CV_16U) throw DatasetError(path + ": expected a 16-bit PNG (value / 256)");
  cv::Mat disparity;
  raw.convertTo(disparity, CV_32F, 1.0 / 256.0);  // 0 stays 0 = no ground truth
  return disparity;
}

std::vector<StereoSample> LoadKittiCollect(const fs::path& root, std::vector<std::string>* errors) {
  // KITTI 2012: image_0/image_1 (+disp_noc); 2015: image_2/image_3 (+disp_noc_0 / disp_occ_0).
  fs::path base = root;
  if (!Exists(base / "image_0") && !Exists(base / "image_2") && Exists(base / "training")) {
    base = base / "training";
  }
  std::string left_dir = "image_0";
  std::string right_dir = "image_1";
  std::vector<std::string> gt_dirs = {"disp_noc", "disp_occ"};
  if (!Exists(base / left_dir)) {
    left_dir = "image_2";
    right_dir = "image_3";
    gt_dirs = {"disp_noc_0", "disp_occ_0"};
  }
  if (!Exists(base / left_dir) || !Exists(base / right_dir)) {
    throw DatasetError(root.string() + ": no image_0/image_1 or image_2/image_3 folders");
  }
  std::string gt_dir;
  for (const std::string& candidate : gt_dirs) {
    if (Exists(base / candidate)) {
      gt_dir = candidate;
      break;
    }
  }
  std::vector<fs::path> lefts;
  for (const auto& entry : fs::directory_iterator(base / left_dir)) {
    const std::string name = entry.path().filename().string();
    if (name.size() > 7 && name.substr(name.size() - 7) == "_10.png") lefts.push_back(entry.path());
  }
  std::sort(lefts.begin(), lefts.end());
  std::vector<StereoSample> samples;
  for (const fs::path& left : lefts) {
    try {
      StereoSample sample;
      sample.name = left.stem().string();
      sample.left = ReadImageFile(left.string(), cv::IMREAD_COLOR);
      sample.right =
          ReadImageFile((base / right_dir / left.filename()).string(), cv::IMREAD_COLOR);
      if (!gt_dir.empty() && Exists(base / gt_dir / left.filename())) {
        sample.disparity = ReadKittiDisparity((base / gt_dir / left.filename()).string());
      }
      CheckSameSize(sample, left.string());
      samples.push_back(std::move(sample));
    } catch (const DatasetError& error) {
      errors->push_back(error.what());
    }
  }
  return samples;
}

std::vector<std::string> Glob(const fs::path& dir, const std::string& pattern) {
  glob_t result;
  std::memset(&result, 0, sizeof(result));
  const std::string full = (dir / pattern).string();
  std::vector<std::string> paths;
  if (glob(full.c_str(), 0, nullptr, &result) == 0) {
    for (size_t i = 0; i < result.gl_pathc; ++i) paths.emplace_back(result.gl_pathv[i]);
  }
  globfree(&result);
  std::sort(paths.begin(), paths.end());
  return paths;
}

}  // namespace

bool ParseDatasetFormat(const std::string& name, DatasetFormat* format) {
  if (name == "middlebury2014") *format = DatasetFormat::kMiddlebury2014;
  else if (name == "middlebury2003") *format = DatasetFormat::kMiddlebury2003;
  else if (name == "kitti") *format = DatasetFormat::kKitti;
  else if (name == "folder") *format = DatasetFormat::kFolder;
  else return false;
  return true;
}

cv::Mat ReadImageFile(const std::string& path, int flags) {
  if (!Exists(path)) throw DatasetError(path + ": file not found");
  cv::Mat image;
  try {
    image = cv::imread(path, flags);
  } catch (const cv::Exception& error) {
    throw DatasetError(path + ": cannot decode image (" + error.err + ")");
  }
  if (image.empty()) throw DatasetError(path + ": cannot decode image (corrupt or not an image)");
  return image;
}

std::string ReadGrayPair(const std::string& left_path, const std::string& right_path,
                         cv::Mat* left, cv::Mat* right) {
  try {
    *left = ReadImageFile(left_path, cv::IMREAD_GRAYSCALE);
    *right = ReadImageFile(right_path, cv::IMREAD_GRAYSCALE);
  } catch (const DatasetError& error) {
    return error.what();
  }
  return "";
}

cv::Mat ToGray(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

cv::Mat ParsePfm(const std::string& bytes, const std::string& name) {
  std::istringstream in(bytes);
  std::string magic;
  long width = 0;
  long height = 0;
  double scale = 0.0;
  if (!(in >> magic)) throw DatasetError(name + ": empty file");
  if (magic != "Pf" && magic != "PF") {
    throw DatasetError(name + ": not a PFM file (magic '" + magic.substr(0, 8) + "')");
  }
  if (!(in >> width >> height >> scale)) throw DatasetError(name + ": malformed PFM header");
  if (width <= 0 || height <= 0 || width > 100000 || height > 100000 || scale == 0.0 || !std::isfinite(scale)) {
    throw DatasetError(name + ": invalid PFM size or scale");
  }
  in.get();  // the single whitespace byte that ends the header
  const int channels = magic == "PF" ? 3 : 1;
  const size_t row_bytes = static_cast<size_t>(width) * channels * sizeof(float);
  // Check the payload before allocating: a forged header must not claim gigabytes.
  const std::streamoff header = in.tellg();
  if (header < 0 || bytes.size() - static_cast<size_t>(header) < row_bytes * static_cast<size_t>(height)) {
    throw DatasetError(name + ": truncated PFM data (expected " + std::to_string(width) + "x" +
                       std::to_string(height) + "x" + std::to_string(channels) + " floats)");
  }
  cv::Mat image(static_cast<int>(height), static_cast<int>(width), CV_32FC(channels));
  const bool swap_bytes = (scale > 0);  // positive scale = big-endian; this host is little-endian
  const char* data = bytes.data() + header;
  for (int r = static_cast<int>(height) - 1; r >= 0; --r) {  // PFM stores the bottom row first
    char* row = reinterpret_cast<char*>(image.ptr<float>(r));
    std::memcpy(row, data, row_bytes);
    data += row_bytes;
    if (swap_bytes) {
      for (size_t k = 0; k < row_bytes; k += 4) {
        std::swap(row[k], row[k + 3]);
        std::swap(row[k + 1], row[k + 2]);
      }
    }
  }
  return image;
}

cv::Mat ReadPfm(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DatasetError(path + ": cannot open");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return ParsePfm(bytes.str(), path);
}

void WritePfm(const std::string& path, const cv::Mat& image) {
  CV_Assert(image.type() == CV_32FC1);
  std::ofstream out(path, std::ios::binary);
  if (!out) throw DatasetError(path + ": cannot write");
  out << "Pf\n" << image.cols << " " << image.rows << "\n-1\n";
  for (int r = image.rows - 1; r >= 0; --r) {
    out.write(reinterpret_cast<const char*>(image.ptr<float>(r)),
              static_cast<std::streamsize>(image.cols * sizeof(float)));
  }
}

std::map<std::string, std::string> ParseCalibText(const std::string& text) {
  static const std::regex kPair(R"(([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(\[[^\]]*\]|[^\s\[\]]+))");
  std::map<std::string, std::string> values;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), kPair);
       it != std::sregex_iterator(); ++it) {
    values[(*it)[1].str()] = (*it)[2].str();
  }
  return values;
}

StereoCalibration CalibFromText(const std::string& text, const std::string& path) {
  const auto values = ParseCalibText(text);
  for (const char* key : {"cam0", "cam1", "baseline"}) {
    if (!values.count(key)) throw DatasetError(path + ": missing '" + key + "'");
  }
  const std::vector<double> cam0 = ParseMatrix(values.at("cam0"), path, "cam0");
  const std::vector<double> cam1 = ParseMatrix(values.at("cam1"), path, "cam1");
  StereoCalibration calibration;
  calibration.focal_px = cam0[0];
  calibration.cx_left = cam0[2];
  calibration.cy = cam0[5];
  calibration.cx_right = cam1[2];
  calibration.baseline_m = ParseNumber(values.at("baseline"), path, "baseline") / 1000.0;
  if (!(calibration.focal_px > 0) || !(calibration.baseline_m > 0)) {
    throw DatasetError(path + ": focal length and baseline must be positive");
  }
  calibration.valid = true;
  return calibration;
}

StereoCalibration ReadMiddleburyCalib(const std::string& path) { return CalibFromText(ReadText(path), path); }

std::string FolderOptions::Check() const {
  if (left_glob.empty() || right_glob.empty()) return "--left-glob and --right-glob are required";
  if (!(gt_scale > 0)) return "--gt-scale must be > 0";
  return "";
}

DatasetLoad LoadDataset(DatasetFormat format, const std::string& input_dir,
                        const FolderOptions& folder_options) {
  DatasetLoad load;
  const fs::path root(input_dir);
  if (!fs::is_directory(root)) {
    load.errors.push_back(input_dir + ": not a directory");
    return load;
  }
  auto load_each = [&](const std::vector<fs::path>& dirs, auto loader) {
    for (const fs::path& dir : dirs) {
      try {
        load.samples.push_back(loader(dir));
      } catch (const DatasetError& error) {
        load.errors.push_back(error.what());
      } catch (const cv::Exception& error) {
        load.errors.push_back(dir.string() + ": " + error.err);
      }
    }
  };
  switch (format) {
    case DatasetFormat::kMiddlebury2014:
      load_each(SortedSubdirsContaining(root, {"im0.png"}), LoadMiddlebury2014Scene);
      break;
    case DatasetFormat::kMiddlebury2003:
      load_each(SortedSubdirsContaining(root, {"imL.png", "im2.png", "im2.ppm"}),
                LoadMiddlebury2003Scene);
      break;
    case DatasetFormat::kKitti:
      try {
        load.samples = LoadKittiCollect(root, &load.errors);
      } catch (const DatasetError& error) {
        load.errors.push_back(error.what());
      }
      break;
    case DatasetFormat::kFolder: {
      const std::string problem = folder_options.Check();
      if (!problem.empty()) {
        load.errors.push_back(problem);
        break;
      }
      const auto lefts = Glob(root, folder_options.left_glob);
      const auto rights = Glob(root, folder_options.right_glob);
      const auto gts = folder_options.gt_glob.empty() ? std::vector<std::string>()
                                                      : Glob(root, folder_options.gt_glob);
      if (lefts.size() != rights.size() || (!gts.empty() && gts.size() != lefts.size())) {
        load.errors.push_back(input_dir + ": globs match " + std::to_string(lefts.size()) +
                              " left, " + std::to_string(rights.size()) + " right and " +
                              std::to_string(gts.size()) + " ground-truth files; they must pair up");
        break;
      }
      if (lefts.empty()) load.errors.push_back(input_dir + ": --left-glob matches no file");
      for (size_t i = 0; i < lefts.size(); ++i) {
        try {
          StereoSample sample;
          sample.name = fs::path(lefts[i]).stem().string();
          sample.left = ReadImageFile(lefts[i], cv::IMREAD_COLOR);
          sample.right = ReadImageFile(rights[i], cv::IMREAD_COLOR);
          if (!gts.empty()) {
            const cv::Mat raw = ReadImageFile(gts[i], cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
            raw.convertTo(sample.disparity, CV_32F, 1.0 / folder_options.gt_scale);
          }
          CheckSameSize(sample, lefts[i]);
          load.samples.push_back(std::move(sample));
        } catch (const DatasetError& error) {
          load.errors.push_back(error.what());
        }
      }
      break;
    }
  }
  return load;
}

}  // namespace wide_baseline_stereo
