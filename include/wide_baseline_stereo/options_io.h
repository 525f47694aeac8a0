#pragma once
// Option tables shared by every family: one named field per struct member, read from the YAML
// in config/ and from the command line (where '_' may be written '-'), so every default lives
// in the structs only. Also the small JSON and YAML helpers the tools share.

#include <opencv2/core/persistence.hpp>

#include <functional>
#include <map>
#include <string>
#include <variant>
#include <vector>

namespace wide_baseline_stereo {

/// One named field of an options struct, so that YAML, the command line and printing share one
/// table per struct instead of one setter per field.
struct OptionField {
  std::string name;
  std::variant<double*, int*, bool*, std::string*> target;
};
/// Sets the field called `key`; "" on success, "unknown option '<key>'" or the parse error.
std::string SetOptionField(const std::vector<OptionField>& fields, const std::string& key,
                           const std::string& value);
std::map<std::string, std::string> OptionFieldValues(const std::vector<OptionField>& fields);

/// Reads the scalar entries of top-level mapping `section` of a YAML file (ROS-style YAML, no
/// %YAML directive needed) as key -> text; section "" reads the top-level scalars. Returns "" on success, else the error naming the file.
std::string ReadYamlSection(const std::string& path, const std::string& section,
                            std::map<std::string, std::string>* values);

/// Applies the scalar entries of several top-level mappings of a YAML file to their field
/// tables; a missing section keeps its defaults. "" or "<path>: <section>.<problem>".
struct YamlSection {
  std::string name;
  std::vector<OptionField> fields;
};
std::string LoadYamlSections(const std::string& path, const std::vector<YamlSection>& sections);
/// One flat table of every section's fields, named "<section>.<field>".
std::vector<OptionField> FlattenSections(const std::vector<YamlSection>& sections);

/// Text of a number for JSON: up to 12 significant digits, `null` for NaN and infinity.
std::string JsonNumber(double value, int significant_digits = 12);
/// A JSON string literal with quotes, backslashes and control characters escaped.
std::string JsonString(const std::string& text);

/// Reads a YAML file for cv::FileStorage (adds the %YAML directive, strips comments).
/// Returns "" and fills `storage`, or the error naming the file.
std::string OpenYaml(const std::string& path, cv::FileStorage* storage);

/// Simple command-line parser: positional arguments and --key value / --key=value / --flag.
struct CommandLine {
  std::vector<std::string> positional;
  std::map<std::string, std::string> options;  // key with '-' turned into '_'; flags map to "true"
  std::string error;
  /// The value of `key` (with '_'), or `fallback` where it was not given.
  std::string Option(const std::string& key, const std::string& fallback) const {
    const auto found = options.find(key);
    return found == options.end() ? fallback : found->second;
  }
};
/// `flags` lists the keys (with '_') that take no value.
CommandLine ParseCommandLine(int argc, char** argv, const std::vector<std::string>& flags);

/// Applies every command-line option except the `reserved` keys to `fields`; "" or the first
/// error.
std::string ApplyCommandLine(const CommandLine& line, const std::vector<std::string>& reserved,
                             const std::vector<OptionField>& fields);

/// Parses "true/false/1/0/yes/no".
bool ParseBool(const std::string& text, bool* value);

}  // namespace wide_baseline_stereo
