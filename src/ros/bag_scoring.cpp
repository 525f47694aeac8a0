#include "bag_scoring.h"

#include "image_conversions.h"
#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/scoring/stamp_pairing.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/String.h>
#include <stereo_msgs/DisparityImage.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <iomanip>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

namespace wide_baseline_stereo {
namespace {

std::string Where(const std::string& bag, const std::string& topic, int index, double stamp) {
  std::ostringstream out;
  out << bag << ": " << topic << " #" << index << " at " << std::fixed << std::setprecision(6)
      << stamp;
  return out.str();
}

}  // namespace

std::string BagScoringOptions::Check() const {
  if (topics.left.empty() || topics.right.empty()) return "left and right topics must be set";
  if (topics.left == topics.right) return "left and right topics must differ";
  if (!(stamp_tolerance_s >= 0.0)) return "stamp_tolerance_s must be >= 0 s";
  if (pairs_at_once < 1 || pairs_at_once > 64) return "pairs_at_once must be 1 to 64";
  return "";
}

std::vector<OptionField> BagScoringOptions::Fields() {
  return {{"left_topic", &topics.left},
          {"right_topic", &topics.right},
          {"disparity_topic", &topics.disparity},
          {"occlusion_mask_topic", &topics.occlusion_mask},
          {"pair_label_topic", &topics.pair_label},
          {"occlusion_map_dir", &occlusion_map_dir},
          {"stamp_tolerance_s", &stamp_tolerance_s},
          {"pairs_at_once", &pairs_at_once}};
}

std::string SetBagOption(const std::string& key, const std::string& value,
                         BagScoringOptions* options) {
  return SetOptionField(options->Fields(), key, value);
}

std::map<std::string, std::string> BagOptionValues(const BagScoringOptions& options) {
  BagScoringOptions copy = options;
  return OptionFieldValues(copy.Fields());
}

namespace {

// One message of a topic, from the first pass: its stamp, and its position on the topic.
struct MessageStamp {
  double stamp_s = 0.0;
  int message_index = 0;
};

enum class Role { kLeft, kRight, kDisparity, kMask, kLabel };

// Decodes one message of `role`; "" or why not.
std::string Decode(const rosbag::MessageInstance& message, Role role, cv::Mat* mat) {
  std::string error;
  try {
    if (role == Role::kDisparity && message.isType<stereo_msgs::DisparityImage>()) {
      const auto disparity = message.instantiate<stereo_msgs::DisparityImage>();
      return DisparityImageToMat(disparity->image, mat, &error) ? "" : error;
    }
    if (!message.isType<sensor_msgs::Image>()) return "unexpected message type " + message.getDataType();
    const auto image = message.instantiate<sensor_msgs::Image>();
    bool ok = false;
    if (role == Role::kLeft || role == Role::kRight) ok = ImageToGray8(*image, mat, &error);
    else if (role == Role::kDisparity) ok = DisparityImageToMat(*image, mat, &error);
    else ok = MaskImageToMat(*image, mat, &error);
    return ok ? "" : error;
  } catch (const std::exception& exception) {
    return std::string("cannot deserialize: ") + exception.what();
  }
}

// The header stamp of a message without decoding its pixels (the payload is not converted).
bool HeaderStamp(const rosbag::MessageInstance& message, double* stamp, std::string* error) {
  try {
    if (const auto disparity = message.instantiate<stereo_msgs::DisparityImage>()) {
      *stamp = disparity->header.stamp.toSec();
      return true;
    }
    if (const auto image = message.instantiate<sensor_msgs::Image>()) {
      *stamp = image->header.stamp.toSec();
      return true;
    }
    *error = "unexpected message type " + message.getDataType();
  } catch (const std::exception& exception) {
    *error = std::string("cannot deserialize: ") + exception.what();
  }
  return false;
}

}  // namespace

// Two passes keep memory bounded: the first reads only stamps and pairs them; the second
// decodes each message when the bag reaches it, scores a pair as soon as its parts are in,
// and frees them. Only pairs whose messages are far apart in the bag are held meanwhile.
namespace {

// What the first pass of ScoreBag reads: each role's header stamps with their message index on
// the topic, and the pair labels.
struct BagIndex {
  std::unique_ptr<rosbag::Bag> bag;
  std::map<Role, std::vector<MessageStamp>> stamps;
  std::vector<std::pair<double, std::string>> labels;  // (bag time, name)
  long readable = 0;     // messages before a corrupt record, if any
  bool complete = true;  // false: a corrupt record ended the read
};

// The first pass over `topics`; false (and why in `issues`) where the bag cannot be opened.
bool IndexBag(const std::string& bag_path, const BagScoringOptions& options, const std::map<std::string, Role>& roles,
              const std::vector<std::string>& topics, BagIndex* index, std::vector<std::string>* issues) {
  try {
    index->bag = std::make_unique<rosbag::Bag>(bag_path, rosbag::bagmode::Read);
    rosbag::View view(*index->bag, rosbag::TopicQuery(topics));
    if (view.size() == 0) {
      issues->push_back(bag_path + ": no messages on " + options.topics.left + " or " + options.topics.right +
                        " (see `rosbag info`; set --left-topic/--right-topic)");
    }
    std::map<std::string, int> counts;
    try {
      for (const rosbag::MessageInstance& message : view) {
        const std::string& topic = message.getTopic();
        const int message_index = counts[topic]++;
        ++index->readable;
        double stamp = message.getTime().toSec();
        if (roles.at(topic) == Role::kLabel) {  // tiny: kept from the first pass
          const auto label = message.instantiate<std_msgs::String>();
          if (label)
            index->labels.emplace_back(stamp, label->data);
          else
            issues->push_back(Where(bag_path, topic, message_index, stamp) + ": not a std_msgs/String; ignored");
          continue;
        }
        std::string error;
        if (!HeaderStamp(message, &stamp, &error)) {
          issues->push_back(Where(bag_path, topic, message_index, stamp) + ": " + error + "; skipped");
          continue;
        }
        index->stamps[roles.at(topic)].push_back({stamp, message_index});
      }
    } catch (const std::exception& exception) {
      // A corrupt chunk ends the read; what was read before it is still scored.
      issues->push_back(bag_path + ": read stopped by a corrupt record (" + std::string(exception.what()) + ")");
      index->complete = false;
    }
  } catch (const std::exception& exception) {
    issues->push_back(bag_path + ": cannot open bag (" + std::string(exception.what()) + ")");
    return false;
  }
  return true;
}

}  // namespace

bool ScoreBag(const std::string& bag_path, const BagScoringOptions& options,
              const ScdqemOptions& scdqem, BagScoringRun* run, const PairProgress& progress,
              const std::function<bool(double stamp_s)>& include) {
  std::map<std::string, Role> roles = {{options.topics.left, Role::kLeft}, {options.topics.right, Role::kRight}};
  if (!options.topics.disparity.empty()) roles[options.topics.disparity] = Role::kDisparity;
  if (!options.topics.occlusion_mask.empty()) roles[options.topics.occlusion_mask] = Role::kMask;
  if (!options.topics.pair_label.empty()) roles[options.topics.pair_label] = Role::kLabel;
  std::vector<std::string> topics;
  for (const auto& [topic, role] : roles) topics.push_back(topic);
  BagIndex index;
  if (!IndexBag(bag_path, options, roles, topics, &index, &run->issues)) return false;
  std::unique_ptr<rosbag::Bag>& bag = index.bag;
  std::map<Role, std::vector<MessageStamp>>& stamps = index.stamps;
  std::vector<std::pair<double, std::string>>& labels = index.labels;
  const long readable = index.readable;
  bool bag_ok = index.complete;

  std::sort(labels.begin(), labels.end());
  std::vector<double> label_stamps;
  for (const auto& entry : labels) label_stamps.push_back(entry.first);
  auto stamps_of = [&stamps](Role role) {
    std::vector<double> values;
    for (const MessageStamp& m : stamps[role]) values.push_back(m.stamp_s);
    return values;
  };
  const std::vector<MessageStamp>& lefts = stamps[Role::kLeft];
  const std::vector<MessageStamp>& rights = stamps[Role::kRight];
  std::vector<int> lonely_left, lonely_right;
  const std::vector<StampPair> pairs = PairByStamp(stamps_of(Role::kLeft), stamps_of(Role::kRight),
                                                   options.stamp_tolerance_s, &lonely_left, &lonely_right);
  for (int i : lonely_left) {
    run->issues.push_back(Where(bag_path, options.topics.left, lefts[i].message_index, lefts[i].stamp_s) +
                          ": no right image within tolerance; skipped");
  }
  for (int j : lonely_right) {
    run->issues.push_back(Where(bag_path, options.topics.right, rights[j].message_index, rights[j].stamp_s) +
                          ": no left image within tolerance; skipped");
  }

  // What each pair needs, by (role, message index on the topic).
  struct PairState {
    int parts_needed = 0;
    cv::Mat left, right, disparity, mask;
    std::string left_error, right_error;
    bool wants_disparity = false, wants_mask = false;
  };
  std::vector<PairState> states(pairs.size());
  std::map<std::pair<Role, int>, std::vector<size_t>> needed_by;
  const std::vector<double> disparity_stamps = stamps_of(Role::kDisparity);
  const std::vector<double> mask_stamps = stamps_of(Role::kMask);
  std::vector<bool> wanted_pair(pairs.size(), true);
  for (size_t p = 0; p < pairs.size(); ++p) {
    const double stamp = lefts[pairs[p].first].stamp_s;
    if (include && !include(stamp)) {
      wanted_pair[p] = false;
      continue;
    }
    needed_by[{Role::kLeft, lefts[pairs[p].first].message_index}].push_back(p);
    needed_by[{Role::kRight, rights[pairs[p].second].message_index}].push_back(p);
    states[p].parts_needed = 2;
    const int d = NearestStamp(disparity_stamps, stamp, options.stamp_tolerance_s);
    if (d >= 0) {
      needed_by[{Role::kDisparity, stamps[Role::kDisparity][d].message_index}].push_back(p);
      states[p].wants_disparity = true;
      ++states[p].parts_needed;
      const int m = NearestStamp(mask_stamps, stamp, options.stamp_tolerance_s);
      if (m >= 0) {
        needed_by[{Role::kMask, stamps[Role::kMask][m].message_index}].push_back(p);
        states[p].wants_mask = true;
        ++states[p].parts_needed;
      }
    } else if (!disparity_stamps.empty()) {
      run->issues.push_back(Where(bag_path, options.topics.left, lefts[pairs[p].first].message_index, stamp) +
                            ": no ground truth within tolerance; scored without it");
    }
  }

  std::vector<PairRecord> records(pairs.size());
  std::vector<bool> submitted(pairs.size(), false);
  const int total = static_cast<int>(std::count(wanted_pair.begin(), wanted_pair.end(), true));
  if (total == 0) return bag_ok;  // nothing of this bag is wanted: no second read
  int done = 0;
  // With pairs_at_once > 1 the scoring threads share run->issues, done and progress.
  std::mutex report_mutex;
  auto report = [&](const std::string& issue) {
    std::lock_guard<std::mutex> lock(report_mutex);
    run->issues.push_back(issue);
  };
  auto score = [&](size_t p) {
    PairState& state = states[p];
    const MessageStamp& left = lefts[pairs[p].first];
    PairRecord& record = records[p];
    record.source = bag_path;
    record.stamp_s = left.stamp_s;
    const int named = NearestStamp(label_stamps, left.stamp_s, options.stamp_tolerance_s);
    if (named >= 0) {
      record.label = labels[named].second;
    } else {
      std::ostringstream label;
      label << "t=" << std::fixed << std::setprecision(3) << left.stamp_s;
      record.label = label.str();
    }
    const std::string where = Where(bag_path, options.topics.left, left.message_index, left.stamp_s);
    cv::Mat occlusion_map;
    if (!state.left_error.empty() || !state.right_error.empty()) {
      // Read but not scorable: reported as a record with its reason, like any failed pair.
      record.score.error = !state.left_error.empty() ? "left image: " + state.left_error
                                                     : "right image: " + state.right_error;
    } else {
      // A throw is this pair's error, not the end of the run (nor, on a scoring thread, of the
      // process).
      try {
        record.score = ScorePair(state.left, state.right, state.disparity,
                                 state.disparity.empty() ? cv::Mat() : state.mask, scdqem,
                                 options.occlusion_map_dir.empty() ? nullptr : &occlusion_map);
      } catch (const std::exception& exception) {
        record.score = PairScore();
        record.score.error = std::string("scoring threw: ") + exception.what();
      }
    }
    if (!record.score.error.empty()) {
      report(where + ": pair not scored: " + record.score.error);
    } else if (!occlusion_map.empty()) {
      const std::string path = options.occlusion_map_dir + "/" + std::to_string(p) + "_occlusion.png";
      try {
        if (!cv::imwrite(path, occlusion_map)) report(path + ": cannot write");
      } catch (const cv::Exception& exception) {  // on a scoring thread it would end the process
        report(path + ": cannot write (" + exception.what() + ")");
      }
    }
    state = PairState();  // free the images
    std::lock_guard<std::mutex> lock(report_mutex);
    ++done;
    if (progress) progress(record, done, total);
  };
  // Pairs whose parts have all arrived wait here for a scoring thread; the reader waits while
  // pairs_at_once of them wait, so that the images held stay bounded.
  std::deque<size_t> ready;
  std::mutex ready_mutex;
  std::condition_variable ready_changed;
  bool reading = true;
  std::vector<std::thread> scorers;
  auto scorer = [&] {
    for (;;) {
      std::unique_lock<std::mutex> lock(ready_mutex);
      ready_changed.wait(lock, [&] { return !ready.empty() || !reading; });
      if (ready.empty()) return;
      const size_t p = ready.front();
      ready.pop_front();
      lock.unlock();
      ready_changed.notify_all();
      score(p);
    }
  };
  for (int t = 0; options.pairs_at_once > 1 && t < options.pairs_at_once; ++t) {
    scorers.emplace_back(scorer);
  }
  auto submit = [&](size_t p) {
    submitted[p] = true;
    if (scorers.empty()) return score(p);
    std::unique_lock<std::mutex> lock(ready_mutex);
    ready_changed.wait(lock, [&] {
      return ready.size() < static_cast<size_t>(options.pairs_at_once);
    });
    ready.push_back(p);
    lock.unlock();
    ready_changed.notify_all();
  };
  try {
    rosbag::View view(*bag, rosbag::TopicQuery(topics));
    std::map<std::string, int> counts;
    long seen = 0;
    for (const rosbag::MessageInstance& message : view) {
      if (seen++ >= readable) break;
      const std::string& topic = message.getTopic();
      const Role role = roles.at(topic);
      const int index = counts[topic]++;
      const auto wanted = needed_by.find({role, index});
      if (wanted == needed_by.end()) continue;
      cv::Mat mat;
      const std::string error = Decode(message, role, &mat);
      if (!error.empty()) {
        double stamp = message.getTime().toSec();
        std::string ignored;
        HeaderStamp(message, &stamp, &ignored);
        const char* what = role == Role::kDisparity ? "; scored without ground truth"
                           : role == Role::kMask    ? "; scored without the mask"
                                                    : "";
        report(Where(bag_path, topic, index, stamp) + ": " + error + what);
      }
      for (size_t p : wanted->second) {
        PairState& state = states[p];
        if (role == Role::kLeft) state.left = mat, state.left_error = error;
        else if (role == Role::kRight) state.right = mat, state.right_error = error;
        else if (role == Role::kDisparity) state.disparity = mat;
        else state.mask = mat;
        if (--state.parts_needed == 0) submit(p);
      }
    }
  } catch (const std::exception& exception) {
    report(bag_path + ": second read stopped (" + std::string(exception.what()) + ")");
    bag_ok = false;
  }
  for (size_t p = 0; p < pairs.size(); ++p) {
    if (wanted_pair[p] && !submitted[p])
      submit(p);  // parts lost to a corrupt record: scored with what arrived
  }
  {
    std::lock_guard<std::mutex> lock(ready_mutex);
    reading = false;
  }
  ready_changed.notify_all();
  for (std::thread& thread : scorers) thread.join();
  for (size_t p = 0; p < pairs.size(); ++p) {
    if (wanted_pair[p]) run->records.push_back(std::move(records[p]));
  }
  return bag_ok;
}

std::vector<double> ListPairStamps(const std::string& bag_path, const BagScoringOptions& options) {
  std::vector<double> stamps;
  BagScoringRun scratch;  // its issues are reported when the pairs are scored
  ScoreBag(bag_path, options, ScdqemOptions(), &scratch, {}, [&stamps](double stamp_s) {
    stamps.push_back(stamp_s);
    return false;
  });
  return stamps;
}

}  // namespace wide_baseline_stereo
