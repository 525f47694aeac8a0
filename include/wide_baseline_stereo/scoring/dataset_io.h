#pragma once
// Readers for the stereo dataset layouts in ../shared/data (Middlebury 2014 / MiddEval3,
// Middlebury 2001/2003 "v2", KITTI 2012/2015, and a generic folder of globs).
// Every malformed file raises DatasetError naming the file and the reason.

#include <opencv2/core.hpp>

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace wide_baseline_stereo {

class DatasetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class DatasetFormat { kMiddlebury2014, kMiddlebury2003, kKitti, kFolder };
bool ParseDatasetFormat(const std::string& name, DatasetFormat* format);

/// Canonical occlusion-mask values used in bags written by this package.
constexpr uint8_t kMaskUnknown = 0;
constexpr uint8_t kMaskOccluded = 128;
constexpr uint8_t kMaskVisible = 255;

struct StereoCalibration {
  bool valid = false;
  double focal_px = 0.0;
  double cx_left = 0.0;   // px
  double cx_right = 0.0;  // px; disparity offset doffs = cx_right - cx_left
  double cy = 0.0;        // px
  double baseline_m = 0.0;
};

struct StereoSample {
  std::string name;          // e.g. "Adirondack", "000010_10"
  cv::Mat left;              // CV_8UC1 or CV_8UC3 (BGR), as stored
  cv::Mat right;
  cv::Mat disparity;         // CV_32F left disparity in px, undefined = 0 or inf; may be empty
  cv::Mat occlusion_mask;    // CV_8U canonical (kMask*); may be empty
  StereoCalibration calibration;
  int disparity_range = 0;   // search range the dataset states (calib ndisp, info.txt); 0 = unknown
};

/// Parses a PFM file (Pf or PF, either endianness, bottom-to-top rows) into CV_32FC1/CV_32FC3.
cv::Mat ReadPfm(const std::string& path);
/// The same from the file's bytes; `name` names it in the DatasetError.
cv::Mat ParsePfm(const std::string& bytes, const std::string& name);
/// Writes a single-channel little-endian PFM.
void WritePfm(const std::string& path, const cv::Mat& image);

/// Parses MiddEval3 calib.txt text; whitespace and line breaks around keys and values are
/// tolerated. Keys are returned with their raw values ("[ ... ]" kept for matrices).
std::map<std::string, std::string> ParseCalibText(const std::string& text);
/// Interprets calib.txt (cam0, cam1, baseline in mm) into a StereoCalibration; `path` names the
/// file in errors.
StereoCalibration ReadMiddleburyCalib(const std::string& path);
/// The same from the file's text; `path` names it in the DatasetError.
StereoCalibration CalibFromText(const std::string& text, const std::string& path);

struct FolderOptions {
  std::string left_glob;   // relative to INPUT_DIR, e.g. "left/*.png"
  std::string right_glob;
  std::string gt_glob;     // optional
  double gt_scale = 1.0;   // ground truth = pixel value / scale; 0 = undefined

  std::string Check() const;
};

struct DatasetLoad {
  std::vector<StereoSample> samples;
  std::vector<std::string> errors;  // one per sample that could not be read, naming the file
};

/// Loads every pair of a dataset folder; a bad sample is reported in `errors` and skipped.
DatasetLoad LoadDataset(DatasetFormat format, const std::string& input_dir,
                        const FolderOptions& folder_options = FolderOptions());

/// Reads an image file or raises DatasetError naming it.
cv::Mat ReadImageFile(const std::string& path, int flags);

/// Reads two images as CV_8UC1; "" or the error naming the file.
std::string ReadGrayPair(const std::string& left_path, const std::string& right_path,
                         cv::Mat* left, cv::Mat* right);

/// CV_8UC3 (BGR) -> CV_8UC1; single-channel images are returned as they are.
cv::Mat ToGray(const cv::Mat& image);

}  // namespace wide_baseline_stereo
