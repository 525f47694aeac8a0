#include "wide_baseline_stereo/options_io.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace wide_baseline_stereo {
namespace {

std::string ToText(double value) {
  std::ostringstream out;
  out << std::setprecision(12) << value;
  return out.str();
}

std::string ParseDouble(const std::string& key, const std::string& text, double* value) {
  try {
    size_t used = 0;
    *value = std::stod(text, &used);
    if (used == text.size()) return "";
  } catch (const std::exception&) {
  }
  return key + ": '" + text + "' is not a number";
}

std::string ParseInt(const std::string& key, const std::string& text, int* value) {
  try {
    size_t used = 0;
    *value = std::stoi(text, &used);
    if (used == text.size()) return "";
  } catch (const std::exception&) {
  }
  return key + ": '" + text + "' is not an integer";
}

}  // namespace

std::string SetOptionField(const std::vector<OptionField>& fields, const std::string& key,
                           const std::string& value) {
  for (const OptionField& field : fields) {
    if (field.name != key) continue;
    if (auto* target = std::get_if<double*>(&field.target)) return ParseDouble(key, value, *target);
    if (auto* target = std::get_if<int*>(&field.target)) return ParseInt(key, value, *target);
    if (auto* target = std::get_if<bool*>(&field.target)) {
      return ParseBool(value, *target) ? "" : key + ": expected true or false";
    }
    *std::get<std::string*>(field.target) = value;
    return "";
  }
  return "unknown option '" + key + "'";
}

std::map<std::string, std::string> OptionFieldValues(const std::vector<OptionField>& fields) {
  std::map<std::string, std::string> values;
  for (const OptionField& field : fields) {
    if (auto* target = std::get_if<double*>(&field.target)) values[field.name] = ToText(**target);
    else if (auto* target = std::get_if<int*>(&field.target)) values[field.name] = std::to_string(**target);
    else if (auto* target = std::get_if<bool*>(&field.target)) values[field.name] = **target ? "true" : "false";
    else values[field.name] = *std::get<std::string*>(field.target);
  }
  return values;
}

bool ParseBool(const std::string& text, bool* value) {
  std::string lower = text;
  std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
  if (lower == "true" || lower == "1" || lower == "yes") *value = true;
  else if (lower == "false" || lower == "0" || lower == "no") *value = false;
  else return false;
  return true;
}

std::string OpenYaml(const std::string& path, cv::FileStorage* storage) {
  std::ifstream in(path);
  if (!in) return path + ": cannot open";
  // OpenCV's parser wants its %YAML directive (ROS YAML files have none) and keeps trailing
  // comments in plain strings, so comments are stripped here first.
  std::stringstream text;
  text << "%YAML:1.0\n";
  std::string line;
  while (std::getline(in, line)) {
    bool quoted = false;
    for (size_t i = 0; i < line.size(); ++i) {
      if (line[i] == '"' || line[i] == '\'') quoted = !quoted;
      if (!quoted && line[i] == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
        line.resize(i);
        break;
      }
    }
    text << line << "\n";
  }
  try {
    storage->open(text.str(), cv::FileStorage::READ | cv::FileStorage::MEMORY);
  } catch (const cv::Exception& error) {
    return path + ": malformed YAML (" + error.err + ")";
  }
  return storage->isOpened() ? "" : path + ": malformed YAML";
}

std::string LoadYamlSections(const std::string& path, const std::vector<YamlSection>& sections) {
  for (const YamlSection& section : sections) {
    std::map<std::string, std::string> values;
    const std::string error = ReadYamlSection(path, section.name, &values);
    if (!error.empty()) {
      if (error.find("no mapping") != std::string::npos) continue;  // section left at defaults
      return error;
    }
    for (const auto& [key, value] : values) {
      const std::string problem = SetOptionField(section.fields, key, value);
      if (!problem.empty()) return path + ": " + section.name + "." + problem;
    }
  }
  return "";
}

std::vector<OptionField> FlattenSections(const std::vector<YamlSection>& sections) {
  std::vector<OptionField> all;
  for (const YamlSection& section : sections) {
    for (OptionField field : section.fields) {
      field.name = section.name + "." + field.name;
      all.push_back(field);
    }
  }
  return all;
}

std::string JsonNumber(double value, int significant_digits) {
  if (!std::isfinite(value)) return "null";
  std::ostringstream out;
  out << std::setprecision(significant_digits) << value;
  return out.str();
}

std::string JsonString(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof(buffer), "\\u%04x", c);
      out += buffer;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string ReadYamlSection(const std::string& path, const std::string& section,
                            std::map<std::string, std::string>* values) {
  cv::FileStorage storage;
  const std::string error = OpenYaml(path, &storage);
  if (!error.empty()) return error;
  // Section "": the top-level scalars (the mappings are other sections).
  const cv::FileNode node = section.empty() ? storage.root() : storage[section];
  if (node.empty() || !node.isMap()) return path + ": no mapping '" + section + "'";
  for (const cv::FileNode& entry : node) {
    if (section.empty() && (entry.isMap() || entry.isSeq())) continue;
    if (entry.isString()) {
      (*values)[entry.name()] = static_cast<std::string>(entry);
    } else if (entry.isInt()) {
      (*values)[entry.name()] = std::to_string(static_cast<int>(entry));
    } else if (entry.isReal()) {
      (*values)[entry.name()] = ToText(static_cast<double>(entry));
    } else {
      return path + ": '" + section + "." + entry.name() + "' must be a scalar";
    }
  }
  return "";
}

std::string ApplyCommandLine(const CommandLine& line, const std::vector<std::string>& reserved,
                             const std::vector<OptionField>& fields) {
  for (const auto& [key, value] : line.options) {
    if (std::find(reserved.begin(), reserved.end(), key) != reserved.end()) continue;
    const std::string error = SetOptionField(fields, key, value);
    if (!error.empty()) return error;
  }
  return "";
}

CommandLine ParseCommandLine(int argc, char** argv, const std::vector<std::string>& flags) {
  CommandLine line;
  for (int i = 1; i < argc; ++i) {
    std::string argument = argv[i];
    if (argument.rfind("--", 0) != 0 || argument.size() == 2) {
      line.positional.push_back(argument);
      continue;
    }
    std::string key = argument.substr(2);
    std::string value;
    bool has_value = false;
    const size_t equals = key.find('=');
    if (equals != std::string::npos) {
      value = key.substr(equals + 1);
      key = key.substr(0, equals);
      has_value = true;
    }
    std::replace(key.begin(), key.end(), '-', '_');
    const bool is_flag = std::find(flags.begin(), flags.end(), key) != flags.end();
    if (is_flag) {
      line.options[key] = has_value ? value : "true";
      continue;
    }
    if (!has_value) {
      if (i + 1 >= argc) {
        line.error = "--" + key + " needs a value";
        return line;
      }
      value = argv[++i];
    }
    line.options[key] = value;
  }
  return line;
}

}  // namespace wide_baseline_stereo
