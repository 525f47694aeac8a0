#include "wide_baseline_stereo/scoring/score_report.h"

#include "wide_baseline_stereo/options_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace wide_baseline_stereo {
namespace {

std::string Number(double value, int precision = 4) {
  if (!std::isfinite(value)) return "-";
  std::ostringstream out;
  out << std::fixed << std::setprecision(precision) << value;
  return out.str();
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) out += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

double Poa(const PairScore& score) {
  return score.has_ground_truth ? score.ground_truth.poa : std::nan("");
}
double Cpl(const PairScore& score) {
  return score.has_ground_truth ? score.ground_truth.cpl : std::nan("");
}

}  // namespace

std::string FormatTable(const std::vector<PairRecord>& records, const DatasetScore& dataset) {
  std::ostringstream out;
  out << std::left << std::setw(4) << "#" << std::setw(28) << "pair" << std::right
      << std::setw(7) << "kp_l" << std::setw(7) << "kp_r" << std::setw(8) << "matches"
      << std::setw(7) << "kept" << std::setw(10) << "AVDISC" << std::setw(8) << "POA_e"
      << std::setw(8) << "CPL_e" << "\n";
  for (size_t i = 0; i < records.size(); ++i) {
    const PairRecord& record = records[i];
    const PairScore& score = record.score;
    std::string label = record.label;
    if (label.size() > 27) label = "..." + label.substr(label.size() - 24);
    out << std::left << std::setw(4) << i << std::setw(28) << label << std::right;
    if (!score.error.empty()) {
      out << "  not scored: " << score.error << "\n";
      continue;
    }
    const CalibrationScore& c = score.calibration;
    out << std::setw(7) << c.keypoints_left << std::setw(7) << c.keypoints_right << std::setw(8)
        << c.matches << std::setw(7) << c.matches_kept << std::setw(10) << Number(c.avdisc, 3)
        << std::setw(8) << Number(Poa(score), 3) << std::setw(8) << Number(Cpl(score), 3) << "\n";
  }
  out << "\nDataset: " << dataset.pairs << " pairs (" << dataset.pairs_with_matches
      << " with kept matches, " << dataset.pairs_with_ground_truth << " with ground truth)\n"
      << "  mean AVDISC " << Number(dataset.mean_avdisc) << " px   std " << Number(dataset.std_avdisc)
      << " px\n"
      << "  DCB " << Number(dataset.dcb, 3) << "   SDC " << Number(dataset.sdc, 3) << "   POA "
      << Number(dataset.poa, 3) << "   CPL " << Number(dataset.cpl, 3) << "\n";
  return out.str();
}

bool WriteCsv(const std::string& path, const std::vector<PairRecord>& records) {
  std::ofstream out(path);
  if (!out) return false;
  out << "index,source,label,stamp,keypoints_left,keypoints_right,matches,matches_kept,avdisc,"
         "has_ground_truth,poa,cpl,occluded_pixels,defined_pixels,matchable_pixels,error\n";
  auto field = [](double value) { return std::isfinite(value) ? JsonNumber(value) : ""; };
  for (size_t i = 0; i < records.size(); ++i) {
    const PairRecord& record = records[i];
    const PairScore& score = record.score;
    const CalibrationScore& c = score.calibration;
    out << (record.index >= 0 ? record.index : static_cast<int>(i)) << ","
        << CsvField(record.source) << "," << CsvField(record.label) << ","
        << JsonNumber(record.stamp_s) << "," << c.keypoints_left << "," << c.keypoints_right << ","
        << c.matches << "," << c.matches_kept << "," << (score.error.empty() ? field(c.avdisc) : "")
        << "," << (score.has_ground_truth ? 1 : 0) << "," << field(Poa(score)) << ","
        << field(Cpl(score)) << "," << score.ground_truth.occluded_pixels << ","
        << score.ground_truth.defined_pixels << "," << score.ground_truth.matchable_pixels << ","
        << CsvField(score.error) << "\n";
  }
  return static_cast<bool>(out);
}

std::string FormatJson(const std::vector<PairRecord>& records, const DatasetScore& dataset,
                       const ScdqemOptions& options, const ShardInfo& shard) {
  ScorePartial partial;
  for (const PairRecord& record : records) partial.Add(record.score);
  // 17 digits: the sums round-trip, so merged shards equal one run to 1e-15.
  auto exact = [](double value) { return JsonNumber(value, 17); };
  std::ostringstream out;
  out << "{\n  \"dataset\": {\n"
      << "    \"pairs\": " << dataset.pairs << ",\n"
      << "    \"pairs_with_matches\": " << dataset.pairs_with_matches << ",\n"
      << "    \"pairs_with_ground_truth\": " << dataset.pairs_with_ground_truth << ",\n"
      << "    \"mean_avdisc\": " << JsonNumber(dataset.mean_avdisc) << ",\n"
      << "    \"std_avdisc\": " << JsonNumber(dataset.std_avdisc) << ",\n"
      << "    \"DCB\": " << JsonNumber(dataset.dcb) << ",\n"
      << "    \"SDC\": " << JsonNumber(dataset.sdc) << ",\n"
      << "    \"POA\": " << JsonNumber(dataset.poa) << ",\n"
      << "    \"CPL\": " << JsonNumber(dataset.cpl) << ",\n"
      << "    \"detector\": " << JsonString(DetectorName(options.features.detector)) << ",\n"
      << "    \"H\": " << JsonNumber(options.h_threshold_px) << ",\n"
      << "    \"occlusion_rule\": " << JsonString(OcclusionRuleName(options.occlusion_rule))
      << ",\n"
      << "    \"occlusion_tolerance_px\": " << JsonNumber(options.occlusion_tolerance_px) << ",\n"
      << "    \"cpl_reading\": " << JsonString(CplReadingName(options.cpl_reading)) << ",\n"
      << "    \"sdc_formula\": " << JsonString(SdcFormulaName(options.sdc_formula)) << ",\n"
      << "    \"ratio_test\": " << JsonNumber(options.features.ratio_test) << ",\n"
      << "    \"cross_check\": " << (options.features.cross_check ? "true" : "false") << "\n"
      << "  },\n  \"shard\": {\"index\": " << shard.index << ", \"count\": " << shard.count
      << "},\n"
      << "  \"partial\": {\"pairs\": " << partial.pairs
      << ", \"pairs_with_matches\": " << partial.pairs_with_matches
      << ", \"pairs_with_ground_truth\": " << partial.pairs_with_ground_truth
      << ", \"sum_avdisc\": " << exact(partial.sum_avdisc)
      << ", \"sum_avdisc_squares\": " << exact(partial.sum_avdisc_squares)
      << ", \"sum_poa\": " << exact(partial.sum_poa) << ", \"sum_cpl\": " << exact(partial.sum_cpl)
      << "},\n  \"pairs\": [";
  for (size_t i = 0; i < records.size(); ++i) {
    const PairRecord& record = records[i];
    const PairScore& score = record.score;
    const CalibrationScore& c = score.calibration;
    out << (i ? "," : "")
        << "\n    {\"index\": " << (record.index >= 0 ? record.index : static_cast<int>(i))
        << ", \"source\": " << JsonString(record.source)
        << ", \"label\": " << JsonString(record.label)
        << ", \"stamp\": " << JsonNumber(record.stamp_s);
    if (!score.error.empty()) {
      out << ", \"error\": " << JsonString(score.error) << "}";
      continue;
    }
    out << ", \"keypoints_left\": " << c.keypoints_left
        << ", \"keypoints_right\": " << c.keypoints_right << ", \"matches\": " << c.matches
        << ", \"matches_kept\": " << c.matches_kept << ", \"avdisc\": " << JsonNumber(c.avdisc)
        << ", \"POA_e\": " << JsonNumber(Poa(score)) << ", \"CPL_e\": " << JsonNumber(Cpl(score));
    if (score.has_ground_truth) {
      out << ", \"occluded_pixels\": " << score.ground_truth.occluded_pixels
          << ", \"defined_pixels\": " << score.ground_truth.defined_pixels
          << ", \"matchable_pixels\": " << score.ground_truth.matchable_pixels;
    }
    out << "}";
  }
  out << "\n  ]\n}\n";
  return out.str();
}

bool WriteJson(const std::string& path, const std::vector<PairRecord>& records,
               const DatasetScore& dataset, const ScdqemOptions& options, const ShardInfo& shard) {
  std::ofstream out(path);
  if (!out) return false;
  out << FormatJson(records, dataset, options, shard);
  return static_cast<bool>(out);
}

bool WriteAvdiscPlot(const std::string& path, const std::vector<PairRecord>& records,
                     const DatasetScore& dataset, double h_threshold_px) {
  // Top: AVDISC per pair, the mean and, where it fits, the +-H window of kept matches. Below:
  // the kept matches per pair. Along the bottom: the pairs' labels (as many as fit).
  const int width = 900, height = 560;
  const int left = 70, right = 20, top = 30, plot_bottom = 330, bars_top = 355, bars_bottom = 455;
  cv::Mat canvas(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<std::pair<int, double>> points;
  double extent = 0.5;
  int most_kept = 1;
  for (size_t i = 0; i < records.size(); ++i) {
    const PairScore& score = records[i].score;
    if (score.error.empty() && std::isfinite(score.calibration.avdisc)) {
      points.emplace_back(static_cast<int>(i), score.calibration.avdisc);
      extent = std::max(extent, std::abs(score.calibration.avdisc) * 1.2);
    }
    most_kept = std::max(most_kept, score.calibration.matches_kept);
  }
  extent = std::min(extent, 1.1 * h_threshold_px);
  const int n = std::max<int>(1, static_cast<int>(records.size()) - 1);
  auto to_x = [&](double i) { return left + static_cast<int>(i * (width - left - right) / n); };
  auto to_y = [&](double v) {
    return top + static_cast<int>((extent - v) / (2 * extent) * (plot_bottom - top));
  };
  const cv::Scalar axis(0, 0, 0), grid(210, 210, 210), line(200, 80, 0), mean(0, 0, 200),
      window(0, 150, 0), bar(150, 150, 150);
  cv::rectangle(canvas, {left, top}, {width - right, plot_bottom}, axis, 1);
  for (int k = -2; k <= 2; ++k) {
    const double v = extent * k / 2.0;
    cv::line(canvas, {left, to_y(v)}, {width - right, to_y(v)}, k == 0 ? axis : grid, 1);
    cv::putText(canvas, Number(v, 2), {5, to_y(v) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1);
  }
  if (h_threshold_px <= extent) {
    for (const double v : {-h_threshold_px, h_threshold_px}) {
      cv::line(canvas, {left, to_y(v)}, {width - right, to_y(v)}, window, 1, cv::LINE_AA);
    }
  }
  if (std::isfinite(dataset.mean_avdisc)) {
    cv::line(canvas, {left, to_y(dataset.mean_avdisc)}, {width - right, to_y(dataset.mean_avdisc)},
             mean, 1, cv::LINE_AA);
  }
  for (size_t k = 0; k < points.size(); ++k) {
    const cv::Point p(to_x(points[k].first), to_y(points[k].second));
    if (k > 0) {
      cv::line(canvas, {to_x(points[k - 1].first), to_y(points[k - 1].second)}, p, line, 1,
               cv::LINE_AA);
    }
    cv::circle(canvas, p, 3, line, cv::FILLED, cv::LINE_AA);
  }
  cv::putText(canvas,
              "AVDISC per pair (px, y_left - y_right); red: mean " +
                  Number(dataset.mean_avdisc, 3) + "  DCB " + Number(dataset.dcb, 3) + "  SDC " +
                  Number(dataset.sdc, 3) + "; kept |dy| <= H = " + Number(h_threshold_px, 2) +
                  " px" + (h_threshold_px <= extent ? " (green)" : ""),
              {left, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.42, axis, 1, cv::LINE_AA);
  // The kept matches per pair, as bars.
  cv::rectangle(canvas, {left, bars_top}, {width - right, bars_bottom}, axis, 1);
  const int bar_width =
      std::max(1, std::min(12, (width - left - right) / std::max<int>(1, records.size()) - 2));
  for (size_t i = 0; i < records.size(); ++i) {
    const int kept = records[i].score.calibration.matches_kept;
    const int x = to_x(static_cast<double>(i)),
              y = bars_bottom - kept * (bars_bottom - bars_top) / most_kept;
    cv::rectangle(canvas, {x - bar_width / 2, y}, {x + bar_width / 2, bars_bottom}, bar,
                  cv::FILLED);
  }
  cv::putText(canvas, "kept matches per pair (max " + std::to_string(most_kept) + ")",
              {left, bars_top - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.42, axis, 1, cv::LINE_AA);
  cv::putText(canvas, std::to_string(most_kept), {5, bars_top + 10}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              axis, 1);
  cv::putText(canvas, "0", {5, bars_bottom}, cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1);
  // Labels in two staggered rows, every k-th so that they do not overlap (about 12 characters
  // each).
  const int label_px = 75, spacing = std::max(1, (width - left - right) / std::max(1, n));
  const int every = std::max(1, (2 * label_px + spacing - 1) / (2 * spacing));
  for (size_t i = 0; i < records.size(); i += every) {
    std::string label = records[i].label;
    if (label.size() > 12) label = label.substr(0, 11) + "~";
    const int row = static_cast<int>((i / every) % 2);
    cv::putText(canvas, label,
                {to_x(static_cast<double>(i)) - 3 * static_cast<int>(label.size()),
                 bars_bottom + 18 + 16 * row},
                cv::FONT_HERSHEY_SIMPLEX, 0.35, axis, 1, cv::LINE_AA);
  }
  cv::putText(canvas,
              "pairs (" + std::to_string(records.size()) + ", by index" +
                  (every > 1 ? "; every " + std::to_string(every) + "th labelled" : std::string()) +
                  ")",
              {width / 2 - 80, height - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.45, axis, 1, cv::LINE_AA);
  try {
    return cv::imwrite(path, canvas);
  } catch (const cv::Exception&) {
    return false;
  }
}

}  // namespace wide_baseline_stereo
