#include "bag_scoring.h"

#include "image_conversions.h"
#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/stamp_pairing.h"

#include <opencv2/imgcodecs.hpp>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <stereo_msgs/DisparityImage.h>

#include <cmath>
#include <iomanip>
#include <sstream>

namespace wide_baseline_stereo {
namespace {

struct StampedMat {
  double stamp_s = 0.0;
  int message_index = 0;  // index of the message on its topic, for error messages
  cv::Mat mat;
};

std::string Where(const std::string& bag, const std::string& topic, int index, double stamp) {
  std::ostringstream out;
  out << bag << ": " << topic << " #" << index << " at " << std::fixed << std::setprecision(6)
      << stamp;
  return out.str();
}

std::vector<double> Stamps(const std::vector<StampedMat>& items) {
  std::vector<double> stamps;
  for (const StampedMat& item : items) stamps.push_back(item.stamp_s);
  return stamps;
}

}  // namespace

std::string BagScoringOptions::Check() const {
  if (topics.left.empty() || topics.right.empty()) return "left and right topics must be set";
  if (topics.left == topics.right) return "left and right topics must differ";
  if (!(stamp_tolerance_s >= 0.0)) return "stamp_tolerance_s must be >= 0 s";
  return "";
}

std::string SetBagOption(const std::string& key, const std::string& value,
                         BagScoringOptions* options) {
  if (key == "left_topic") options->topics.left = value;
  else if (key == "right_topic") options->topics.right = value;
  else if (key == "disparity_topic") options->topics.disparity = value;
  else if (key == "occlusion_mask_topic") options->topics.occlusion_mask = value;
  else if (key == "occlusion_map_dir") options->occlusion_map_dir = value;
  else if (key == "stamp_tolerance_s") {
    try {
      size_t used = 0;
      options->stamp_tolerance_s = std::stod(value, &used);
      if (used != value.size()) throw std::invalid_argument(value);
    } catch (const std::exception&) {
      return key + ": '" + value + "' is not a number";
    }
  } else {
    return "unknown option '" + key + "'";
  }
  return "";
}

std::map<std::string, std::string> BagOptionValues(const BagScoringOptions& options) {
  std::ostringstream tolerance;
  tolerance << std::setprecision(12) << options.stamp_tolerance_s;
  return {{"left_topic", options.topics.left},
          {"right_topic", options.topics.right},
          {"disparity_topic", options.topics.disparity},
          {"occlusion_mask_topic", options.topics.occlusion_mask},
          {"occlusion_map_dir", options.occlusion_map_dir},
          {"stamp_tolerance_s", tolerance.str()}};
}

bool ScoreBag(const std::string& bag_path, const BagScoringOptions& options,
              const ScdqemOptions& scdqem, BagScoringRun* run, const PairProgress& progress) {
  std::vector<StampedMat> lefts, rights, disparities, masks;
  std::map<std::string, int> counts;
  bool bag_ok = true;
  try {
    rosbag::Bag bag(bag_path, rosbag::bagmode::Read);
    std::vector<std::string> topics = {options.topics.left, options.topics.right};
    if (!options.topics.disparity.empty()) topics.push_back(options.topics.disparity);
    if (!options.topics.occlusion_mask.empty()) topics.push_back(options.topics.occlusion_mask);
    rosbag::View view(bag, rosbag::TopicQuery(topics));
    if (view.size() == 0) {
      run->issues.push_back(bag_path + ": no messages on " + options.topics.left + " or " +
                            options.topics.right + " (see `rosbag info`; set --left-topic/"
                            "--right-topic)");
    }
    try {
      for (const rosbag::MessageInstance& message : view) {
        const std::string& topic = message.getTopic();
        const int index = counts[topic]++;
        double stamp = message.getTime().toSec();
        std::string error;
        StampedMat item;
        item.message_index = index;
        bool ok = false;
        try {
          if (topic == options.topics.disparity &&
              message.isType<stereo_msgs::DisparityImage>()) {
            const auto disparity = message.instantiate<stereo_msgs::DisparityImage>();
            stamp = disparity->header.stamp.toSec();
            ok = DisparityImageToMat(disparity->image, &item.mat, &error);
          } else if (message.isType<sensor_msgs::Image>()) {
            const auto image = message.instantiate<sensor_msgs::Image>();
            stamp = image->header.stamp.toSec();
            if (topic == options.topics.left || topic == options.topics.right) {
              ok = ImageToGray8(*image, &item.mat, &error);
            } else if (topic == options.topics.disparity) {
              ok = DisparityImageToMat(*image, &item.mat, &error);
            } else {
              ok = MaskImageToMat(*image, &item.mat, &error);
            }
          } else {
            error = "unexpected message type " + message.getDataType();
          }
        } catch (const std::exception& exception) {
          error = std::string("cannot deserialize: ") + exception.what();
        }
        if (!ok) {
          run->issues.push_back(Where(bag_path, topic, index, stamp) + ": " + error + "; skipped");
          continue;
        }
        item.stamp_s = stamp;
        if (topic == options.topics.left) lefts.push_back(std::move(item));
        else if (topic == options.topics.right) rights.push_back(std::move(item));
        else if (topic == options.topics.disparity) disparities.push_back(std::move(item));
        else masks.push_back(std::move(item));
      }
    } catch (const std::exception& exception) {
      // A corrupt chunk ends the read; what was read before it is still scored.
      run->issues.push_back(bag_path + ": read stopped by a corrupt record (" +
                            std::string(exception.what()) + ")");
      bag_ok = false;
    }
  } catch (const std::exception& exception) {
    run->issues.push_back(bag_path + ": cannot open bag (" + std::string(exception.what()) + ")");
    return false;
  }

  std::vector<int> lonely_left, lonely_right;
  const std::vector<StampPair> pairs = PairByStamp(
      Stamps(lefts), Stamps(rights), options.stamp_tolerance_s, &lonely_left, &lonely_right);
  for (int i : lonely_left) {
    run->issues.push_back(Where(bag_path, options.topics.left, lefts[i].message_index,
                                lefts[i].stamp_s) + ": no right image within tolerance; skipped");
  }
  for (int j : lonely_right) {
    run->issues.push_back(Where(bag_path, options.topics.right, rights[j].message_index,
                                rights[j].stamp_s) + ": no left image within tolerance; skipped");
  }
  const std::vector<double> disparity_stamps = Stamps(disparities);
  const std::vector<double> mask_stamps = Stamps(masks);
  int done = 0;
  for (const StampPair& pair : pairs) {
    const StampedMat& left = lefts[pair.first];
    const StampedMat& right = rights[pair.second];
    PairRecord record;
    record.source = bag_path;
    record.stamp_s = left.stamp_s;
    std::ostringstream label;
    label << "t=" << std::fixed << std::setprecision(3) << left.stamp_s;
    record.label = label.str();
    cv::Mat disparity, mask;
    const int d = NearestStamp(disparity_stamps, left.stamp_s, options.stamp_tolerance_s);
    if (d >= 0) disparity = disparities[d].mat;
    const int m = NearestStamp(mask_stamps, left.stamp_s, options.stamp_tolerance_s);
    if (m >= 0 && d >= 0) mask = masks[m].mat;
    if (d < 0 && !disparities.empty()) {
      run->issues.push_back(Where(bag_path, options.topics.left, left.message_index, left.stamp_s) +
                            ": no ground truth within tolerance; scored without it");
    }
    cv::Mat occlusion_map;
    record.score = ScorePair(left.mat, right.mat, disparity, mask, scdqem,
                             options.occlusion_map_dir.empty() ? nullptr : &occlusion_map);
    if (!record.score.error.empty()) {
      run->issues.push_back(Where(bag_path, options.topics.left, left.message_index, left.stamp_s) +
                            ": pair not scored: " + record.score.error);
    } else if (!occlusion_map.empty()) {
      const std::string path = options.occlusion_map_dir + "/" +
                               std::to_string(run->records.size()) + "_occlusion.png";
      if (!cv::imwrite(path, occlusion_map)) run->issues.push_back(path + ": cannot write");
    }
    run->records.push_back(record);
    ++done;
    if (progress) progress(run->records.back(), done, static_cast<int>(pairs.size()));
  }
  return bag_ok;
}

}  // namespace wide_baseline_stereo
