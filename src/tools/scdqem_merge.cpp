// scdqem_merge PART.json... [--json OUT.json] [--csv OUT.csv] [--plot OUT.png] [--quiet]
// Adds up the JSON reports of `scdqem_scorer --shard I/N` runs (or of any scdqem_scorer runs):
// the dataset figures come from the summed "partial" blocks, so they equal one unsharded run's;
// the pairs are listed in index order. Every part must use the same metric settings (detector,
// H, occlusion rule and tolerance, CPL reading, SDC formula, ratio test, cross-check).
// docs/scdqem.md has examples.
#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/scoring/scdqem_options.h"
#include "wide_baseline_stereo/scoring/score_report.h"

#include <json/json.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

namespace wbs = wide_baseline_stereo;

namespace {

const char kUsage[] =
    "usage: scdqem_merge PART.json... [--json OUT.json] [--csv OUT.csv] [--plot OUT.png] "
    "[--quiet]\n"
    "Merges scdqem_scorer JSON reports (e.g. the shards of --shard I/N) into one.\n"
    "Exit status: 0 merged, 1 an output could not be written, 2 bad input (the file is named).\n";

// The settings that must agree across parts, as (JSON key in "dataset", SetScdqemOption key).
const std::pair<const char*, const char*> kSettings[] = {
    {"detector", "detector"},
    {"H", "h_threshold_px"},
    {"occlusion_rule", "occlusion_rule"},
    {"occlusion_tolerance_px", "occlusion_tolerance_px"},
    {"cpl_reading", "cpl_reading"},
    {"sdc_formula", "sdc_formula"},
    {"ratio_test", "ratio_test"},
    {"cross_check", "cross_check"}};

double NumberOrNaN(const Json::Value& value) { return value.isNumeric() ? value.asDouble() : NAN; }

std::string Text(const Json::Value& value) {
  if (value.isString()) return value.asString();
  Json::StreamWriterBuilder writer;
  writer["indentation"] = "";
  return Json::writeString(writer, value);
}

// One pair of a report back as a record (the fields the table, CSV, JSON and plot use).
wbs::PairRecord RecordFrom(const Json::Value& pair) {
  wbs::PairRecord record;
  record.index = pair["index"].asInt();
  record.source = pair["source"].asString();
  record.label = pair["label"].asString();
  record.stamp_s = NumberOrNaN(pair["stamp"]);
  wbs::PairScore& score = record.score;
  if (pair.isMember("error")) {
    score.error = pair["error"].asString();
    return record;
  }
  wbs::CalibrationScore& c = score.calibration;
  c.keypoints_left = pair["keypoints_left"].asInt();
  c.keypoints_right = pair["keypoints_right"].asInt();
  c.matches = pair["matches"].asInt();
  c.matches_kept = pair["matches_kept"].asInt();
  c.avdisc = NumberOrNaN(pair["avdisc"]);
  score.has_ground_truth = pair.isMember("occluded_pixels");
  if (score.has_ground_truth) {
    score.ground_truth.poa = NumberOrNaN(pair["POA_e"]);
    score.ground_truth.cpl = NumberOrNaN(pair["CPL_e"]);
    score.ground_truth.occluded_pixels = pair["occluded_pixels"].asInt();
    score.ground_truth.defined_pixels = pair["defined_pixels"].asInt();
    score.ground_truth.matchable_pixels = pair["matchable_pixels"].asInt();
  }
  return record;
}

}  // namespace

int main(int argc, char** argv) {
  const wbs::CommandLine line = wbs::ParseCommandLine(argc, argv, {"quiet", "help"});
  if (line.options.count("help")) {
    std::cout << kUsage;
    return 0;
  }
  for (const auto& [key, value] : line.options) {
    if (key != "json" && key != "csv" && key != "plot" && key != "quiet") {
      std::cerr << "scdqem_merge: unknown option --" << key << "\n" << kUsage;
      return 2;
    }
  }
  if (!line.error.empty() || line.positional.empty()) {
    std::cerr << "scdqem_merge: " << (line.error.empty() ? "no report given" : line.error) << "\n"
              << kUsage;
    return 2;
  }
  wbs::ScorePartial partial;
  wbs::ScdqemOptions options;
  std::vector<wbs::PairRecord> records;
  std::map<int, std::string> index_source;  // which part holds each pair index
  Json::Value first_dataset;
  for (const std::string& path : line.positional) {
    std::ifstream in(path);
    Json::Value root;
    Json::CharReaderBuilder reader;
    std::string errors;
    if (!in || !Json::parseFromStream(reader, in, &root, &errors) || !root.isObject()) {
      std::cerr << "scdqem_merge: " << path << ": not a JSON report"
                << (errors.empty() ? "" : " (" + errors + ")") << "\n";
      return 2;
    }
    const Json::Value& sums = root["partial"];
    if (!sums.isObject() || !root["dataset"].isObject() || !root["pairs"].isArray()) {
      std::cerr
          << "scdqem_merge: " << path
          << ": no \"partial\", \"dataset\" or \"pairs\" (not written by this scdqem_scorer)\n";
      return 2;
    }
    const Json::Value& dataset = root["dataset"];
    if (first_dataset.isNull()) {
      first_dataset = dataset;
      for (const auto& [json_key, option_key] : kSettings) {
        const std::string error =
            wbs::SetScdqemOption(option_key, Text(dataset[json_key]), &options);
        if (!error.empty()) {
          std::cerr << "scdqem_merge: " << path << ": \"" << json_key << "\": " << error << "\n";
          return 2;
        }
      }
    } else {
      for (const auto& [json_key, option_key] : kSettings) {
        if (dataset[json_key] != first_dataset[json_key]) {
          std::cerr << "scdqem_merge: " << path << ": \"" << json_key << "\" is "
                    << Text(dataset[json_key]) << ", but " << line.positional.front() << " has "
                    << Text(first_dataset[json_key])
                    << ": parts scored with different settings do not merge\n";
          return 2;
        }
      }
    }
    wbs::ScorePartial part;
    part.pairs = sums["pairs"].asInt();
    part.pairs_with_matches = sums["pairs_with_matches"].asInt();
    part.pairs_with_ground_truth = sums["pairs_with_ground_truth"].asInt();
    part.sum_avdisc = sums["sum_avdisc"].asDouble();
    part.sum_avdisc_squares = sums["sum_avdisc_squares"].asDouble();
    part.sum_poa = sums["sum_poa"].asDouble();
    part.sum_cpl = sums["sum_cpl"].asDouble();
    partial.Merge(part);
    for (const Json::Value& pair : root["pairs"]) {
      wbs::PairRecord record = RecordFrom(pair);
      const auto [where, fresh] = index_source.emplace(record.index, path);
      if (!fresh) {
        std::cerr << "scdqem_merge: " << path << ": pair index " << record.index << " is also in "
                  << where->second << " (the same shard twice, or shards of different runs)\n";
        return 2;
      }
      records.push_back(std::move(record));
    }
  }
  std::sort(records.begin(), records.end(),
            [](const wbs::PairRecord& a, const wbs::PairRecord& b) { return a.index < b.index; });
  const wbs::DatasetScore dataset = wbs::FinishScores(partial, options);
  if (!line.options.count("quiet")) std::cout << wbs::FormatTable(records, dataset);
  int status = 0;
  if (line.options.count("json") &&
      !wbs::WriteJson(line.options.at("json"), records, dataset, options)) {
    std::cerr << "scdqem_merge: cannot write " << line.options.at("json") << "\n";
    status = 1;
  }
  if (line.options.count("csv") && !wbs::WriteCsv(line.options.at("csv"), records)) {
    std::cerr << "scdqem_merge: cannot write " << line.options.at("csv") << "\n";
    status = 1;
  }
  if (line.options.count("plot") &&
      !wbs::WriteAvdiscPlot(line.options.at("plot"), records, dataset, options.h_threshold_px)) {
    std::cerr << "scdqem_merge: cannot write " << line.options.at("plot") << "\n";
    status = 1;
  }
  return status;
}
