// The scdqem_scorer and dataset_to_bag executables as a user runs them (no roscore).
#include <gtest/gtest.h>
#include <json/json.h>

#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace {

struct CommandResult {
  int status = -1;
  std::string output;  // stdout and stderr
};

CommandResult Execute(const std::string& command) {
  CommandResult run;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return run;
  char buffer[4096];
  while (fgets(buffer, sizeof(buffer), pipe) != nullptr) run.output += buffer;
  const int raw = pclose(pipe);
  run.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  return run;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

const std::string kScorer = WBS_SCORER;
const std::string kImporter = WBS_IMPORTER;
const std::string kOut = std::string(WBS_TEST_OUT) + "/cli";

std::string FixtureBag() {
  fs::create_directories(kOut);
  const std::string bag = kOut + "/fixture.bag";
  if (!fs::exists(bag)) {
    const CommandResult run = Execute(kImporter + " --format middlebury2003 " + WBS_FIXTURES +
                            "/middlebury2003 " + bag);
    EXPECT_EQ(run.status, 0) << run.output;
  }
  return bag;
}

}  // namespace

TEST(ScorerCli, WritesTableJsonCsvPlotAndOcclusionMaps) {
  const std::string bag = FixtureBag();
  fs::create_directories(kOut + "/maps");
  const CommandResult run = Execute(kScorer + " " + bag + " --json " + kOut + "/s.json --csv " + kOut +
                          "/s.csv --plot " + kOut + "/s.png --occlusion-map-dir " + kOut + "/maps");
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find("DCB"), std::string::npos) << run.output;
  const std::string json = ReadFile(kOut + "/s.json");
  for (const char* key : {"\"dataset\"", "\"pairs\"", "\"mean_avdisc\"", "\"DCB\"", "\"SDC\"",
                          "\"POA\"", "\"CPL\"", "\"avdisc\"", "\"POA_e\"", "\"CPL_e\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << "\n" << json;
  }
  EXPECT_EQ(json.find("null"), std::string::npos) << "every figure exists with ground truth";
  // dataset_to_bag names each pair (/stereo/pair_label), and the reports show the name.
  EXPECT_NE(json.find("\"label\": \"tsukuba\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"label\": \"venus\""), std::string::npos) << json;
  EXPECT_NE(run.output.find("venus"), std::string::npos) << run.output;
  const std::string csv = ReadFile(kOut + "/s.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3) << csv;  // header + 2 pairs
  EXPECT_GT(fs::file_size(kOut + "/s.png"), 1000u);
  EXPECT_TRUE(fs::exists(kOut + "/maps/0_occlusion.png"));
  EXPECT_TRUE(fs::exists(kOut + "/maps/1_occlusion.png"));
}

TEST(ScorerCli, WithoutGroundTruthPoaAndCplAreNull) {
  const std::string bag = FixtureBag();
  const CommandResult run = Execute(kScorer + " " + bag + " --disparity-topic '' --quiet --json " + kOut +
                          "/nogt.json");
  ASSERT_EQ(run.status, 0) << run.output;
  const std::string json = ReadFile(kOut + "/nogt.json");
  EXPECT_NE(json.find("\"POA\": null"), std::string::npos) << json;
  EXPECT_NE(json.find("\"CPL\": null"), std::string::npos) << json;
}

// --robust is the ratio test at 0.8 with cross-checking, and the report says so; an explicit
// --ratio-test still decides.
TEST(ScorerCli, RobustModeIsRecordedInTheReport) {
  const std::string bag = FixtureBag();
  CommandResult run = Execute(kScorer + " " + bag + " --quiet --json " + kOut + "/plain.json");
  ASSERT_EQ(run.status, 0) << run.output;
  std::string json = ReadFile(kOut + "/plain.json");
  EXPECT_NE(json.find("\"ratio_test\": 0,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"cross_check\": false"), std::string::npos) << json;
  run = Execute(kScorer + " " + bag + " --robust --quiet --json " + kOut + "/robust.json");
  ASSERT_EQ(run.status, 0) << run.output;
  json = ReadFile(kOut + "/robust.json");
  EXPECT_NE(json.find("\"ratio_test\": 0.8,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"cross_check\": true"), std::string::npos) << json;
  run = Execute(kScorer + " " + bag + " --robust --ratio-test 0.7 --quiet --json " + kOut +
                "/robust07.json");
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_NE(ReadFile(kOut + "/robust07.json").find("\"ratio_test\": 0.7,"), std::string::npos);
  // A robust shard and a plain one do not merge.
  run =
      Execute(std::string(WBS_MERGE) + " " + kOut + "/plain.json " + kOut + "/robust.json --quiet");
  EXPECT_EQ(run.status, 2);
}

TEST(ScorerCli, PairsWithoutANameKeepTheirStamp) {
  const std::string bag = FixtureBag();
  const CommandResult run = Execute(kScorer + " " + bag + " --pair-label-topic '' --quiet --json " +
                                    kOut + "/unnamed.json");
  ASSERT_EQ(run.status, 0) << run.output;
  const std::string json = ReadFile(kOut + "/unnamed.json");
  EXPECT_NE(json.find("\"label\": \"t="), std::string::npos) << json;
  EXPECT_EQ(json.find("tsukuba"), std::string::npos) << json;
}

TEST(ScorerCli, BadOptionsExitTwoAndSayWhy) {
  CommandResult run = Execute(kScorer + " x.bag --detector brisk");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("brisk"), std::string::npos) << run.output;
  run = Execute(kScorer + " x.bag --H -1");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("h_threshold_px"), std::string::npos) << run.output;
  run = Execute(kScorer + " x.bag --no-such-option 1");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("no_such_option"), std::string::npos) << run.output;
  run = Execute(kScorer);
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("no bag"), std::string::npos);
}

TEST(ScorerCli, CorruptBagIsNamedAndOtherBagsStillScored) {
  const std::string bag = FixtureBag();
  const std::string corrupt = kOut + "/corrupt.bag";
  std::ofstream(corrupt) << "not a bag at all";
  const CommandResult run = Execute(kScorer + " " + corrupt + " " + bag + " --quiet --json " + kOut +
                          "/mixed.json");
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find("corrupt.bag: cannot open bag"), std::string::npos) << run.output;
  EXPECT_NE(ReadFile(kOut + "/mixed.json").find("\"pairs\": 2"), std::string::npos);
  const CommandResult only_corrupt = Execute(kScorer + " " + corrupt + " --quiet");
  EXPECT_EQ(only_corrupt.status, 1) << only_corrupt.output;
}

TEST(ScorerCli, PublishWithoutMasterIsAClearError) {
  const CommandResult run = Execute("ROS_MASTER_URI=http://127.0.0.1:1 " + kScorer + " " + FixtureBag() +
                          " --publish --quiet");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("needs a ROS master"), std::string::npos) << run.output;
}

TEST(DatasetToBagCli, MalformedInputIsNamedNeverACrash) {
  const std::string dir = kOut + "/bad_dataset/Scene";
  fs::create_directories(dir);
  std::ofstream(dir + "/im0.png") << "garbage";
  std::ofstream(dir + "/im1.png") << "garbage";
  CommandResult run = Execute(kImporter + " --format middlebury2014 " + kOut + "/bad_dataset " + kOut +
                    "/bad.bag");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.output.find("Scene/im0.png: cannot decode"), std::string::npos) << run.output;
  run = Execute(kImporter + " --format nope a b");
  EXPECT_EQ(run.status, 2);
  run = Execute(kImporter + " --format folder " + std::string(WBS_FIXTURES) + " " + kOut +
                "/f.bag --left-glob 'middlebury2003/*/imL.png'");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.output.find("--right-glob"), std::string::npos) << run.output;
  run = Execute(kImporter + " --format folder " + std::string(WBS_FIXTURES) + " " + kOut +
                "/f.bag --left-glob 'middlebury2003/*/imL.png' --right-glob "
                "'middlebury2003/*/imR.png' --gt-glob 'middlebury2003/*/groundtruth.png' "
                "--gt-scale 8");
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find("wrote 2 pairs"), std::string::npos) << run.output;
}

TEST(StereoMatchCli, WritesAPfmThatReadsBack) {
  const std::string out = kOut + "/tsukuba_ml.pfm";
  const CommandResult run = Execute(std::string(WBS_STEREO_MATCH) + " --left " + WBS_FIXTURES +
                                    "/middlebury2003/tsukuba/imL.png --right " + WBS_FIXTURES +
                                    "/middlebury2003/tsukuba/imR.png --max-disparity 15 "
                                    "--algorithm ml --out " + out);
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_TRUE(fs::exists(kOut + "/tsukuba_ml_sigma.pfm"));
  EXPECT_TRUE(fs::exists(kOut + "/tsukuba_ml.png"));
  // PFM header as Middlebury writes it: Pf, size, negative scale (little-endian).
  std::ifstream in(out, std::ios::binary);
  std::string magic;
  int width = 0, height = 0;
  double scale = 0;
  in >> magic >> width >> height >> scale;
  EXPECT_EQ(magic, "Pf");
  EXPECT_EQ(width, 384);
  EXPECT_EQ(height, 288);
  EXPECT_LT(scale, 0);
  const CommandResult bad = Execute(std::string(WBS_STEREO_MATCH) + " --left x.png --right y.png "
                                    "--max-disparity 15 --algorithm census --out /tmp/z.pfm");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.output.find("algorithm"), std::string::npos) << bad.output;
}

TEST(ScorerCli, ProgressBarOnATerminalOnly) {
  const std::string bag = FixtureBag();
  // `script` gives the scorer a pseudo-terminal as stdout.
  const CommandResult terminal =
      Execute("script -qec '" + kScorer + " " + bag + "' /dev/null");
  ASSERT_EQ(terminal.status, 0) << terminal.output;
  EXPECT_NE(terminal.output.find("] 2/2"), std::string::npos) << terminal.output;
  const CommandResult piped = Execute(kScorer + " " + bag);
  EXPECT_EQ(piped.output.find("] 2/2"), std::string::npos) << piped.output;
}

namespace {

Json::Value ReadJson(const std::string& path) {
  std::ifstream in(path);
  Json::Value root;
  Json::CharReaderBuilder reader;
  std::string errors;
  EXPECT_TRUE(Json::parseFromStream(reader, in, &root, &errors)) << path << ": " << errors;
  return root;
}

// The dataset figures of a merged run against an unsharded one: equal to 1e-9 (null stays null).
void ExpectSameDataset(const Json::Value& merged, const Json::Value& whole) {
  for (const char* key : {"pairs", "pairs_with_matches", "pairs_with_ground_truth", "mean_avdisc",
                          "std_avdisc", "DCB", "SDC", "POA", "CPL"}) {
    const Json::Value& a = merged["dataset"][key];
    const Json::Value& b = whole["dataset"][key];
    if (b.isNull()) {
      EXPECT_TRUE(a.isNull()) << key;
    } else {
      ASSERT_TRUE(a.isNumeric()) << key;
      EXPECT_NEAR(a.asDouble(), b.asDouble(), 1e-9) << key;
    }
  }
}

}  // namespace

// Four pairs (the fixture bag twice) scored whole, then in 4 and in 5 shards (one of them empty),
// with and without ground truth: scdqem_merge gives the whole run's figures, every pair once.
TEST(ScorerCli, ShardsMergeToTheWholeRun) {
  const std::string bag = FixtureBag();
  const std::string copy = kOut + "/fixture_copy.bag";
  fs::copy_file(bag, copy, fs::copy_options::overwrite_existing);
  for (const std::string& extra : {std::string(), std::string(" --disparity-topic ''")}) {
    SCOPED_TRACE(extra.empty() ? "with ground truth" : "without ground truth");
    const std::string base = kScorer + " " + bag + " " + copy + " --quiet" + extra;
    CommandResult run = Execute(base + " --json " + kOut + "/whole.json");
    ASSERT_EQ(run.status, 0) << run.output;
    const Json::Value whole = ReadJson(kOut + "/whole.json");
    ASSERT_EQ(whole["dataset"]["pairs"].asInt(), 4);
    for (int count : {4, 5}) {
      std::string parts;
      for (int index = 0; index < count; ++index) {
        const std::string part =
            kOut + "/part" + std::to_string(index) + "of" + std::to_string(count) + ".json";
        run = Execute(base + " --shard " + std::to_string(index) + "/" + std::to_string(count) +
                      " --json " + part);
        ASSERT_EQ(run.status, 0) << run.output;  // the empty fifth shard too
        const Json::Value shard = ReadJson(part);
        EXPECT_EQ(shard["shard"]["count"].asInt(), count);
        EXPECT_EQ(shard["pairs"].size(), index < 4 ? 1u : 0u);
        if (index < 4) {
          EXPECT_EQ(shard["pairs"][0]["index"].asInt(), index);
        }
        parts += " " + part;
      }
      run = Execute(std::string(WBS_MERGE) + parts + " --quiet --json " + kOut +
                    "/merged.json --csv " + kOut + "/merged.csv --plot " + kOut + "/merged.png");
      ASSERT_EQ(run.status, 0) << run.output;
      const Json::Value merged = ReadJson(kOut + "/merged.json");
      ExpectSameDataset(merged, whole);
      ASSERT_EQ(merged["pairs"].size(), 4u);
      for (int i = 0; i < 4; ++i) EXPECT_EQ(merged["pairs"][i]["index"].asInt(), i);
      const std::string csv = ReadFile(kOut + "/merged.csv");
      EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5) << csv;
      EXPECT_GT(fs::file_size(kOut + "/merged.png"), 1000u);
    }
  }
  // The same shard twice, a shard scored with another H, and a file that is not a report are
  // named and refused.
  CommandResult run = Execute(std::string(WBS_MERGE) + " " + kOut + "/part0of4.json " + kOut +
                              "/part0of4.json --quiet");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("is also in"), std::string::npos) << run.output;
  run =
      Execute(kScorer + " " + bag + " --quiet --H 3 --shard 1/4 --json " + kOut + "/other_h.json");
  ASSERT_EQ(run.status, 0) << run.output;
  run = Execute(std::string(WBS_MERGE) + " " + kOut + "/part0of4.json " + kOut +
                "/other_h.json --quiet");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("\"H\""), std::string::npos) << run.output;
  run = Execute(std::string(WBS_MERGE) + " " + kOut + "/merged.csv --quiet");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("merged.csv: not a JSON report"), std::string::npos) << run.output;
  run = Execute(kScorer + " " + bag + " --shard 4/4");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("--shard takes I/N"), std::string::npos) << run.output;
}
