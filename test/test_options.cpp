#include "wide_baseline_stereo/scoring/scdqem_options.h"

#include <gtest/gtest.h>

namespace wbs = wide_baseline_stereo;

TEST(Options, ConfigYamlMirrorsTheStructDefaults) {
  std::map<std::string, std::string> yaml;
  ASSERT_EQ(wbs::ReadYamlSection(std::string(WBS_CONFIG_DIR) + "/scorer.yaml", "scdqem", &yaml), "");
  // Every key in the YAML parses, and applying them all changes nothing.
  wbs::ScdqemOptions from_yaml;
  for (const auto& [key, value] : yaml) {
    EXPECT_EQ(wbs::SetScdqemOption(key, value, &from_yaml), "") << key;
  }
  const auto defaults = wbs::ScdqemOptionValues(wbs::ScdqemOptions());
  EXPECT_EQ(wbs::ScdqemOptionValues(from_yaml), defaults);
  // And every option is in the YAML.
  for (const auto& entry : defaults) EXPECT_EQ(yaml.count(entry.first), 1u) << entry.first;
  EXPECT_EQ(yaml.size(), defaults.size());
}

TEST(Options, SetOptionExplainsBadValues) {
  wbs::ScdqemOptions options;
  EXPECT_EQ(wbs::SetScdqemOption("h_threshold_px", "3.5", &options), "");
  EXPECT_DOUBLE_EQ(options.h_threshold_px, 3.5);
  EXPECT_EQ(wbs::SetScdqemOption("detector", "orb", &options), "");
  EXPECT_EQ(options.features.detector, wbs::DetectorKind::kOrb);
  EXPECT_NE(wbs::SetScdqemOption("detector", "surf2", &options).find("surf2"), std::string::npos);
  EXPECT_NE(wbs::SetScdqemOption("h_threshold_px", "5px", &options).find("not a number"),
            std::string::npos);
  EXPECT_NE(wbs::SetScdqemOption("cross_check", "maybe", &options), "");
  EXPECT_NE(wbs::SetScdqemOption("no_such_key", "1", &options).find("unknown"), std::string::npos);
}

TEST(Options, CommandLine) {
  const char* argv[] = {"prog", "a.bag", "--h-threshold-px", "3", "--detector=sift", "--publish",
                        "b.bag"};
  const wbs::CommandLine line =
      wbs::ParseCommandLine(7, const_cast<char**>(argv), {"publish"});
  EXPECT_EQ(line.error, "");
  EXPECT_EQ(line.positional, (std::vector<std::string>{"a.bag", "b.bag"}));
  EXPECT_EQ(line.options.at("h_threshold_px"), "3");
  EXPECT_EQ(line.options.at("detector"), "sift");
  EXPECT_EQ(line.options.at("publish"), "true");
  const char* missing[] = {"prog", "--csv"};
  EXPECT_NE(wbs::ParseCommandLine(2, const_cast<char**>(missing), {}).error, "");
}

TEST(Options, MalformedYamlIsAnErrorNamingTheFile) {
  std::map<std::string, std::string> values;
  EXPECT_NE(wbs::ReadYamlSection("/nonexistent.yaml", "scdqem", &values).find("/nonexistent.yaml"),
            std::string::npos);
  EXPECT_NE(wbs::ReadYamlSection(std::string(WBS_CONFIG_DIR) + "/scorer.yaml", "nosuch", &values),
            "");
}
