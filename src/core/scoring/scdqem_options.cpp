#include "wide_baseline_stereo/scoring/scdqem_options.h"

#include <vector>

namespace wide_baseline_stereo {
namespace {

// The numeric and boolean keys; the enumerations are handled by name below.
std::vector<OptionField> PlainFields(ScdqemOptions* options) {
  FeatureOptions& features = options->features;
  return {{"hessian_threshold", &features.surf.hessian_threshold},
          {"surf_octaves", &features.surf.octaves},
          {"surf_octave_layers", &features.surf.octave_layers},
          {"surf_upright", &features.surf.upright},
          {"max_features", &features.max_features},
          {"ratio_test", &features.ratio_test},
          {"cross_check", &features.cross_check},
          {"h_threshold_px", &options->h_threshold_px},
          {"occlusion_tolerance_px", &options->occlusion_tolerance_px},
          {"occlusion_min_fraction", &options->occlusion_min_fraction},
          {"gt_undefined_at_or_below", &options->gt_undefined_at_or_below},
          {"mask_occluded_value", &options->mask_occluded_value}};
}

}  // namespace

std::string SetScdqemOption(const std::string& key, const std::string& value,
                            ScdqemOptions* options) {
  if (key == "detector") {
    return ParseDetectorKind(value, &options->features.detector)
               ? ""
               : "detector: '" + value + "' is not one of surf, sift, akaze, orb";
  }
  if (key == "occlusion_rule") {
    return ParseOcclusionRule(value, &options->occlusion_rule)
               ? ""
               : "occlusion_rule: '" + value + "' is not one of ordering, equality";
  }
  if (key == "cpl_reading") {
    return ParseCplReading(value, &options->cpl_reading)
               ? ""
               : "cpl_reading: '" + value + "' is not one of intersect, literal";
  }
  if (key == "sdc_formula") {
    return ParseSdcFormula(value, &options->sdc_formula)
               ? ""
               : "sdc_formula: '" + value + "' is not one of stddev, printed";
  }
  return SetOptionField(PlainFields(options), key, value);
}

std::map<std::string, std::string> ScdqemOptionValues(const ScdqemOptions& options) {
  ScdqemOptions copy = options;  // the field table points into its struct
  std::map<std::string, std::string> values = OptionFieldValues(PlainFields(&copy));
  values["detector"] = DetectorName(options.features.detector);
  values["occlusion_rule"] = OcclusionRuleName(options.occlusion_rule);
  values["cpl_reading"] = CplReadingName(options.cpl_reading);
  values["sdc_formula"] = SdcFormulaName(options.sdc_formula);
  return values;
}

void UseRobustMatching(ScdqemOptions* options) {
  options->features.ratio_test = 0.8;
  options->features.cross_check = true;
}

}  // namespace wide_baseline_stereo
