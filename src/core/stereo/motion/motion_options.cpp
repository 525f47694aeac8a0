// The motion stage's option tables and their checks.
#include "wide_baseline_stereo/stereo/motion/motion_refinement.h"

#include <string>
#include <vector>

namespace wide_baseline_stereo {

std::vector<OptionField> RansacOptions::Fields() {
  return {{"enabled", &enabled}, {"threshold_px", &threshold_px}, {"confidence", &confidence}};
}
std::string RansacOptions::Check() const {
  if (!(threshold_px > 0)) return "threshold_px must be > 0";
  if (!(confidence > 0 && confidence < 1)) return "confidence must be in (0, 1)";
  return "";
}

std::vector<OptionField> BundleOptions::Fields() {
  return {{"loss", &loss},
          {"loss_scale_px", &loss_scale_px},
          {"sandwich_unit_residual", &sandwich_unit_residual},
          {"common_vertical_std_px", &common_vertical_std_px},
          {"direction_covariance_scale", &direction_covariance_scale},
          {"max_iterations", &max_iterations},
          {"inlier_threshold_px", &inlier_threshold_px},
          {"prior_rotation_sigma_deg", &prior_rotation_sigma_deg},
          {"prior_direction_sigma_deg", &prior_direction_sigma_deg},
          {"prior_direction_sigma_deg_per_m", &prior_direction_sigma_deg_per_m},
          {"match_sigma_px", &match_sigma_px},
          {"covariance_scale", &covariance_scale},
          {"weight_by_position_std", &weight_by_position_std},
          {"min_position_std_px", &min_position_std_px},
          {"weight_by_position_shape", &weight_by_position_shape},
          {"max_negative_disparity_px", &max_negative_disparity_px},
          {"require_convergence", &require_convergence}};
}
std::string BundleOptions::Check() const {
  if (loss != "cauchy" && loss != "huber" && loss != "none") {
    return "loss must be cauchy, huber or none, not '" + loss + "'";
  }
  if (!(loss_scale_px > 0)) return "loss_scale_px must be > 0";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (!(inlier_threshold_px > 0)) return "inlier_threshold_px must be > 0";
  if (!(prior_rotation_sigma_deg >= 0 && prior_direction_sigma_deg >= 0 && prior_direction_sigma_deg_per_m >= 0)) {
    return "prior sigmas must be >= 0 (0 = off)";
  }
  if (!(match_sigma_px > 0)) return "match_sigma_px must be > 0";
  if (!(covariance_scale > 0)) return "covariance_scale must be > 0";
  if (!(common_vertical_std_px >= 0 && common_vertical_std_px <= 10)) return "common_vertical_std_px must be in [0, 10] px";
  if (!(direction_covariance_scale > 0)) return "direction_covariance_scale must be > 0";
  if (!(min_position_std_px > 0)) return "min_position_std_px must be > 0";
  if (!(max_negative_disparity_px >= 0)) return "max_negative_disparity_px must be >= 0";
  return "";
}

std::vector<OptionField> DenseRefinementOptions::Fields() {
  return {{"enabled", &enabled},
          {"min_corner_leverage_px", &min_corner_leverage_px},
          {"grid_columns", &grid_columns},
          {"grid_rows", &grid_rows},
          {"max_correspondences", &max_correspondences},
          {"min_strength", &min_strength},
          {"min_roundness", &min_roundness},
          {"seed_pyramid_level", &seed_pyramid_level},
          {"seed_min_depth_m", &seed_min_depth_m},
          {"seed_whole_width", &seed_whole_width},
          {"max_position_std_px", &max_position_std_px},
          {"max_iterations", &max_iterations},
          {"stop_rotation_change_deg", &stop_rotation_change_deg},
          {"covariance_scale", &covariance_scale},
          {"loss_scale_px", &loss_scale_px},
          {"weight_by_fit_covariance", &weight_by_fit_covariance},
          {"matcher", &matcher},
          {"lk_window_px", &lk_window_px},
          {"lk_grid_columns", &lk_grid_columns},
          {"lk_grid_rows", &lk_grid_rows},
          {"lk_max_corner_leverage_px", &lk_max_corner_leverage_px},
          {"lk_levels", &lk_levels},
          {"lk_max_parallax_px", &lk_max_parallax_px},
          {"lk_high_pass_gain", &lk_high_pass_gain},
          {"lk_covariance_scale", &lk_covariance_scale},
          {"lk_common_vertical_std_px", &lk_common_vertical_std_px},
          {"lk_direction_covariance_scale", &lk_direction_covariance_scale},
          {"lk_backward_levels", &lk_backward_levels},
          {"lk_loss_scale_ratio", &lk_loss_scale_ratio},
          {"lk_loss_min_correspondences", &lk_loss_min_correspondences},
          {"lk_max_round_trip_px", &lk_max_round_trip_px},
          {"lk_affine_radius_px", &lk_affine_radius_px},
          {"lk_affine_max_shift_px", &lk_affine_max_shift_px}};
}
std::string DenseRefinementOptions::Check() const {
  if (!(min_corner_leverage_px >= 0)) return "min_corner_leverage_px must be >= 0 (0 = always)";
  if (grid_columns < 1 || grid_rows < 1) return "grid_columns and grid_rows must be >= 1";
  if (max_correspondences < 12) return "max_correspondences must be >= 12";
  if (!(min_strength >= 0)) return "min_strength must be >= 0";
  if (!(min_roundness >= 0 && min_roundness <= 1)) return "min_roundness must be in [0, 1]";
  if (seed_pyramid_level < 0 || seed_pyramid_level > 3) return "seed_pyramid_level must be in 0..3";
  if (!(seed_min_depth_m > 0)) return "seed_min_depth_m must be > 0";
  if (!(max_position_std_px > 0)) return "max_position_std_px must be > 0";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (!(stop_rotation_change_deg > 0)) return "stop_rotation_change_deg must be > 0";
  if (!(covariance_scale > 0)) return "covariance_scale must be > 0";
  if (!(loss_scale_px >= 0)) return "loss_scale_px must be >= 0 (0 = bundle.loss_scale_px)";
  if (matcher != "auto" && matcher != "affine" && matcher != "lucas_kanade")
    return "matcher must be auto, affine or lucas_kanade";
  if (lk_window_px < 5 || lk_window_px > 51 || lk_window_px % 2 == 0)
    return "lk_window_px must be odd, in 5..51";
  if (lk_grid_columns < 4 || lk_grid_rows < 4 || lk_grid_columns * lk_grid_rows > 65536)
    return "lk_grid_columns and lk_grid_rows must be >= 4, with at most 65536 cells";
  if (lk_levels < 0 || lk_levels > 5) return "lk_levels must be in 0..5";
  if (!(lk_max_round_trip_px > 0)) return "lk_max_round_trip_px must be > 0";
  if (lk_affine_radius_px < 0 || lk_affine_radius_px > 25) return "lk_affine_radius_px must be in 0..25 (0 = off)";
  if (!(lk_affine_max_shift_px > 0)) return "lk_affine_max_shift_px must be > 0 px";
  if (!(lk_max_corner_leverage_px >= 0)) return "lk_max_corner_leverage_px must be >= 0";
  if (!(lk_max_parallax_px > 0)) return "lk_max_parallax_px must be > 0";
  if (!(lk_covariance_scale > 0)) return "lk_covariance_scale must be > 0";
  if (!(lk_direction_covariance_scale > 0)) return "lk_direction_covariance_scale must be > 0";
  if (lk_backward_levels < 0) return "lk_backward_levels must be >= 0";
  if (!(lk_common_vertical_std_px >= 0 && lk_common_vertical_std_px <= 10))
    return "lk_common_vertical_std_px must be in [0, 10] px";
  if (!(lk_loss_scale_ratio >= 0)) return "lk_loss_scale_ratio must be >= 0 (0 = bundle.loss_scale_px)";
  if (lk_loss_min_correspondences < 0) return "lk_loss_min_correspondences must be >= 0";
  if (!(lk_high_pass_gain > 0 && lk_high_pass_gain <= 64)) return "lk_high_pass_gain must be in (0, 64]";
  return "";
}

std::vector<YamlSection> MotionOptions::Sections() {
  return {{"high_pass", high_pass.Fields()}, {"forstner", forstner.Fields()},
          {"matching", matching.Fields()},   {"ransac", ransac.Fields()},
          {"bundle", bundle.Fields()},       {"dense_refinement", dense_refinement.Fields()},
          {"motion", {{"min_matches", &min_matches}, {"rematch_iterations", &rematch_iterations}}}};
}

std::vector<OptionField> MotionOptions::Fields() {
  std::vector<YamlSection> sections = Sections();
  sections.pop_back();  // min_matches keeps its short name on the command line
  std::vector<OptionField> all = FlattenSections(sections);
  all.push_back({"min_matches", &min_matches});
  all.push_back({"rematch_iterations", &rematch_iterations});
  return all;
}

std::string MotionOptions::Check() const {
  for (const auto& [name, problem] :
       {std::make_pair("high_pass", high_pass.Check()), std::make_pair("forstner", forstner.Check()),
        std::make_pair("matching", matching.Check()), std::make_pair("ransac", ransac.Check()),
        std::make_pair("bundle", bundle.Check()),
        std::make_pair("dense_refinement", dense_refinement.Check())}) {
    if (!problem.empty()) return std::string(name) + "." + problem;
  }
  if (min_matches < 6) return "min_matches must be >= 6";
  if (rematch_iterations < 0) return "rematch_iterations must be >= 0";
  return "";
}

}  // namespace wide_baseline_stereo
