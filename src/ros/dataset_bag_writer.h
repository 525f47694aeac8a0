#pragma once
// Writes dataset samples into a bag on the scorer's default topics (BagTopics).

#include "bag_scoring.h"
#include "wide_baseline_stereo/scoring/dataset_io.h"

#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct DatasetBagOptions {
  bool color = false;         // keep bgr8 images; false converts to mono8
  double start_time_s = 1000; // stamp of the first pair; pairs are 1 s apart
  BagTopics topics;
};

/// Writes every sample; throws std::exception (rosbag::BagException, cv::Exception) on I/O errors.
void WriteDatasetBag(const std::vector<StereoSample>& samples, const std::string& path,
                     const DatasetBagOptions& options);

}  // namespace wide_baseline_stereo
