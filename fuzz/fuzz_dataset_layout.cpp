// A dataset folder built from the input -> LoadDataset for every layout. The input is a list of
// files: one byte picks the name from the layouts' names, two give the length, then the bytes.
#include "wide_baseline_stereo/scoring/dataset_io.h"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

namespace fs = std::filesystem;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* kNames[] = {
      "s/im0.png", "s/im1.png", "s/disp0GT.pfm", "s/calib.txt", "s/mask0nocc.png", "s/disp0.pfm",
      "t/imL.png", "t/imR.png", "t/truedispL.pgm", "t/disp2.pgm", "t/disp6.pgm", "t/nonocc.png",
      "image_0/000000_10.png", "image_1/000000_10.png", "disp_occ/000000_10.png", "disp_noc/000000_10.png",
      "image_2/000000_10.png", "image_3/000000_10.png", "disp_occ_0/000000_10.png", "left/a.png", "right/a.png",
      "gt/a.png", "info.txt", "s/info.txt"};
  static const std::string root = [] {
    char pattern[] = "/tmp/wbs_fuzz_layout_XXXXXX";
    return std::string(mkdtemp(pattern));
  }();
  fs::remove_all(root);
  fs::create_directories(root);
  size_t at = 0;
  for (int file = 0; file < 8 && at + 3 <= size; ++file) {
    const std::string name = kNames[data[at] % (sizeof(kNames) / sizeof(kNames[0]))];
    const size_t length = std::min<size_t>(size - at - 3, (data[at + 1] << 8) | data[at + 2]);
    at += 3;
    fs::create_directories((fs::path(root) / name).parent_path());
    std::ofstream(fs::path(root) / name, std::ios::binary).write(reinterpret_cast<const char*>(data + at), length);
    at += length;
  }
  using wide_baseline_stereo::DatasetFormat;
  wide_baseline_stereo::FolderOptions folder;
  folder.left_glob = "left/*.png";
  folder.right_glob = "right/*.png";
  folder.gt_glob = "gt/*.png";
  for (DatasetFormat format : {DatasetFormat::kMiddlebury2014, DatasetFormat::kMiddlebury2003, DatasetFormat::kKitti,
                               DatasetFormat::kFolder}) {
    try {
      const auto load = wide_baseline_stereo::LoadDataset(format, root, folder);
      for (const auto& sample : load.samples) {
        if (sample.left.empty() || sample.right.empty()) __builtin_trap();  // bad samples are errors
      }
    } catch (const wide_baseline_stereo::DatasetError&) {
    }
  }
  return 0;
}
