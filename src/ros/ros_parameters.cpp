#include "ros_parameters.h"

#include <sstream>

namespace wide_baseline_stereo {
namespace {

std::string FlatName(const std::string& reconfigure_name) {
  std::string name = reconfigure_name;
  const size_t underscore = name.find('_');
  if (underscore != std::string::npos) name[underscore] = '.';
  return name;
}

}  // namespace

std::vector<OptionField> NodeInterfaceOptions::Fields() {
  return {{"odom_source", &odom_source},
          {"odom_frame", &odom_frame},
          {"publish_rectified_tf", &publish_rectified_tf},
          {"camera_frame", &camera_frame},
          {"base_frame", &base_frame},
          {"image_transport", &image_transport},
          {"compressed_input", &compressed_input},
          {"queue_size", &queue_size},
          {"odom_history_s", &odom_history_s},
          {"max_odom_extrapolation_s", &max_odom_extrapolation_s},
          {"max_odom_wait_s", &max_odom_wait_s},
          {"max_odom_speed_mps", &max_odom_speed_mps},
          {"tf_timeout_s", &tf_timeout_s},
          {"max_image_pixels", &max_image_pixels},
          {"scale_down_large_images", &scale_down_large_images},
          {"diagnostics_period_s", &diagnostics_period_s},
          {"warn_throttle_s", &warn_throttle_s},
          {"multithreaded_callbacks", &multithreaded_callbacks},
          {"retained_heap_mib", &retained_heap_mib}};
}

std::string NodeInterfaceOptions::Check() const {
  if (odom_source != "topic" && odom_source != "tf") {
    return "odom_source must be topic or tf, not '" + odom_source + "'";
  }
  if (odom_frame.empty()) return "odom_frame must not be empty";
  if (queue_size < 1) return "queue_size must be >= 1";
  if (!(odom_history_s > 0 && max_odom_extrapolation_s >= 0 && tf_timeout_s >= 0 && max_odom_wait_s >= 0)) {
    return "odom_history_s must be > 0; max_odom_extrapolation_s, max_odom_wait_s and tf_timeout_s >= 0";
  }
  if (!(max_odom_speed_mps > 0)) return "max_odom_speed_mps must be > 0";
  if (max_image_pixels < 64) return "max_image_pixels must be >= 64";
  if (retained_heap_mib < 0 || retained_heap_mib > 2047) return "retained_heap_mib must be in [0, 2047]";
  if (!(diagnostics_period_s > 0 && warn_throttle_s >= 0)) {
    return "diagnostics_period_s must be > 0 and warn_throttle_s >= 0";
  }
  return "";
}

std::string LoadRosParameters(const ros::NodeHandle& node, const std::vector<YamlSection>& sections) {
  for (const YamlSection& section : sections) {
    for (const OptionField& field : section.fields) {
      const std::string key = section.name.empty() ? field.name : section.name + "/" + field.name;
      XmlRpc::XmlRpcValue value;
      if (!node.getParam(key, value)) continue;
      std::string text;
      switch (value.getType()) {
        case XmlRpc::XmlRpcValue::TypeBoolean: text = static_cast<bool>(value) ? "true" : "false"; break;
        case XmlRpc::XmlRpcValue::TypeInt: text = std::to_string(static_cast<int>(value)); break;
        case XmlRpc::XmlRpcValue::TypeDouble: {
          std::ostringstream out;
          out.precision(17);
          out << static_cast<double>(value);
          text = out.str();
          break;
        }
        case XmlRpc::XmlRpcValue::TypeString: text = static_cast<std::string>(value); break;
        default: return node.resolveName(key) + ": expected a number, a bool or a string";
      }
      const std::string problem = SetOptionField(section.fields, field.name, text);
      if (!problem.empty()) return node.resolveName(key) + ": " + problem;
    }
  }
  return "";
}

std::string ApplyReconfigure(const dynamic_reconfigure::Config& config, const std::vector<OptionField>& fields) {
  std::string problem;
  auto apply = [&](const std::string& name, const std::string& text) {
    if (problem.empty()) problem = SetOptionField(fields, FlatName(name), text);
  };
  for (const auto& entry : config.doubles) {
    std::ostringstream out;
    out.precision(17);
    out << entry.value;
    apply(entry.name, out.str());
  }
  for (const auto& entry : config.ints) apply(entry.name, std::to_string(entry.value));
  for (const auto& entry : config.bools) apply(entry.name, entry.value ? "true" : "false");
  for (const auto& entry : config.strs) apply(entry.name, entry.value);
  return problem;
}

void FillReconfigure(const std::vector<OptionField>& fields, dynamic_reconfigure::Config* config) {
  const std::map<std::string, std::string> values = OptionFieldValues(fields);
  auto text = [&values](const std::string& name) -> const std::string* {
    const auto found = values.find(FlatName(name));
    return found == values.end() ? nullptr : &found->second;
  };
  for (auto& entry : config->doubles) {
    if (const std::string* value = text(entry.name)) entry.value = std::stod(*value);
  }
  for (auto& entry : config->ints) {
    if (const std::string* value = text(entry.name)) entry.value = std::stoi(*value);
  }
  for (auto& entry : config->bools) {
    bool flag = false;
    if (const std::string* value = text(entry.name); value && ParseBool(*value, &flag)) entry.value = flag;
  }
  for (auto& entry : config->strs) {
    if (const std::string* value = text(entry.name)) entry.value = *value;
  }
}

}  // namespace wide_baseline_stereo
