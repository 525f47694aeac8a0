// stereo_match --left L.png --right R.png --max-disparity N --algorithm ml|sgbm|bm --out D.pfm
// Dense disparity of an already rectified pair (Middlebury, KITTI). Writes D.pfm (little-endian,
// bottom row first, NaN where undefined, as Middlebury writes it), D.png (colour map for people)
// and D_sigma.pfm (sigma_d, every matcher). Other options: --min-disparity, --section-free keys of
// DenseMatchOptions (e.g. --window-radius-px 3 --left-right-check).
#include "wide_baseline_stereo/scoring/dataset_io.h"
#include "wide_baseline_stereo/stereo/dense/dense_matching.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <iostream>

namespace wbs = wide_baseline_stereo;

int main(int argc, char** argv) {
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {"left_right_check", "help"});
  const char* usage =
      "usage: stereo_match --left L.png --right R.png --max-disparity N --algorithm ml|sgbm|bm "
      "--out D.pfm [--min-disparity M] [--window-radius-px R] [--left-right-check] ...\n";
  if (line.options.count("help")) {
    std::cout << usage;
    return 0;
  }
  for (const char* key : {"left", "right", "max_disparity", "out"}) {
    if (!line.error.empty() || !line.options.count(key)) {
      std::cerr << "stereo_match: " << (line.error.empty() ? std::string("need --") + key : line.error)
                << "\n" << usage;
      return 2;
    }
  }
  wbs::DenseMatchOptions options;
  std::string error;
  int max_disparity = 0;
  try {
    max_disparity = std::stoi(line.options.at("max_disparity"));
  } catch (const std::exception&) {
    error = "--max-disparity must be an integer";
  }
  if (error.empty()) {
    error = wbs::ApplyCommandLine(line, {"left", "right", "max_disparity", "out"}, options.Fields());
  }
  options.num_disparities = max_disparity - options.min_disparity + 1;
  if (error.empty()) error = options.Check();
  if (!error.empty()) {
    std::cerr << "stereo_match: " << error << "\n";
    return 2;
  }
  cv::Mat left, right;
  error = wbs::ReadGrayPair(line.options.at("left"), line.options.at("right"), &left, &right);
  if (!error.empty()) {
    std::cerr << "stereo_match: " << error << "\n";
    return 2;
  }
  const wbs::DisparityResult result = wbs::ComputeDisparity(left, right, options);
  if (!result.error.empty()) {
    std::cerr << "stereo_match: " << result.error << "\n";
    return 2;
  }
  const std::string out = line.options.at("out");
  try {
    wbs::WritePfm(out, result.disparity);
    const std::string stem = out.size() > 4 && out.substr(out.size() - 4) == ".pfm"
                                 ? out.substr(0, out.size() - 4) : out;
    wbs::WritePfm(stem + "_sigma.pfm", result.sigma);
    cv::Mat scaled, colour;
    result.disparity.convertTo(scaled, CV_8U, 255.0 / std::max(1, max_disparity));
    cv::applyColorMap(scaled, colour, cv::COLORMAP_TURBO);
    colour.setTo(cv::Scalar(0, 0, 0), ~(result.disparity == result.disparity));
    cv::imwrite(stem + ".png", colour);
  } catch (const std::exception& exception) {
    std::cerr << "stereo_match: cannot write " << out << ": " << exception.what() << "\n";
    return 1;
  }
  std::cout << options.algorithm << ": " << result.valid << " of " << left.total()
            << " pixels with a disparity, " << result.seconds << " s\n";
  return 0;
}
