#pragma once
// Dense disparity on a rectified pair behind one interface:
//   ml    maximum-likelihood template matching (Olson; DESIGN.md): per pixel the distance
//         D = min over q near (x - d, y) of |(x - d, y) - q| + alpha |I_L(x, y) - I_R(q)|, a
//         likelihood mixing a Gaussian in D with a constant for pixels without a match, and
//         the log-likelihood summed over a window with running sums. Sub-pixel disparity and
//         its standard deviation come from a parabola through the window sums of the Gaussian
//         term alone at the best disparity and its neighbours: sigma_d^2 = (residual at the
//         sub-pixel optimum / N) / curvature, times a calibration factor for the window's
//         correlated pixels; that term is quadratic in the shift and does not lock to
//         whole pixels as the mixture's peak does. The cost volume
//         is streamed one disparity at a time: memory is O(W H), never O(W H D).
//   ml_sgm the same per-pixel ML cost (a 16-level table of the clamped intensity difference) over
//         a small window, aggregated semi-globally along five paths in one streamed pass of int16
//         SIMD arithmetic (O(W D) memory); the left-right check from the same pass; sub-pixel and
//         sigma_d as in ml
//   sgbm  OpenCV StereoSGBM (MODE_SGBM_3WAY), as in ../shared/ANCHORS.md
//   bm    OpenCV StereoBM with the x-Sobel prefilter
//         OpenCV's matchers give no sigma_d: it is the window fit at their disparity, the
//         Gauss-Newton form of ml's (SSD / N) / sum g^2 over sgm_subpixel_radius_px on the
//         high-passed images, with sigma_calibration, min_sigma_px and the slant term
//         (sigma_source "window_fit"; max_sigma_px where the window is flat)
// Disparity d = x_left - x_right, px; NaN where there is no estimate.

#include "wide_baseline_stereo/options_io.h"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace wide_baseline_stereo {

struct DenseMatchOptions {
  std::string algorithm = "ml";      // ml | ml_sgm | sgbm | bm
  int min_disparity = 0;             // px
  int num_disparities = 128;         // px searched from min_disparity (sgbm/bm: rounded up to 16)
  int window_radius_px = 7;          // ml window (2r+1)^2 (sgbm uses a 5 px block, bm 15 px)
  double prefilter_sigma_px = 4.0;   // ml: subtract a Gaussian blur first (illumination); 0 = off
  double alpha_px_per_dn = 0.25;     // ml: intensity difference in px of image distance
  double match_sigma_px = 0.7;       // ml: sigma of the matched density of D
  double outlier_probability = 0.15; // ml: weight of the constant density (occlusion, no match)
  double min_mean_log_likelihood = -1.0;  // ml: prune where the window's mean is lower; the
                                          // floor is log(outlier_probability) = -1.9
  double max_sigma_px = 1.0;        // ml: prune where sigma_d (before the slant term) is larger;
                                    // sgbm, bm: sigma_d where the window is flat
  double sigma_calibration = 1.6;   // all: sigma_d's factor sqrt(N / N_eff) for the window's
                                    // correlated pixels, measured on the simulator (config/)
  double min_sigma_px = 0.02;       // all: floor of sigma_d (quantisation, resampling)
  double sigma_slant_factor = 0.3;  // all: sigma_d also holds this times r |grad d|, the
                                    // spread a flat window meets on slanted terrain; 0 = off
  double sigma_support_power = 0;   // all: sigma_d is divided by f^this, f the fraction of the
                                    // fit window's pixels that kept a disparity: survivors among
                                    // dropped neighbours (weak texture, slant, occlusion) err
                                    // more than the fit says; 0 = off
  double min_likelihood_margin = 0.005; // ml: prune where the best disparity's mean
                                        // log-likelihood beats the next non-adjacent peak by less
  int speckle_window_px = 100;       // all: regions smaller than this (px) are removed
  double speckle_range_px = 2.0;     //   when their disparity varies within this range
  bool left_right_check = true;      // ml, ml_sgm: drop pixels whose right-view match disagrees
  double left_right_tolerance_px = 2.0;  // px, between whole-pixel winners
  int uniqueness_ratio = 10;         // sgbm/bm, OpenCV percent
  int view_border_margin_px = 0;     // all, where the views' coverage is given (DropNearViewBorder):
                                     // drop a disparity whose left pixel or matched right pixel
                                     // lies within this of where a view leaves its source image;
                                     // 0 = off
  int subpixel_iterations = 0;       // ml, ml_sgm: Gauss-Newton steps on the resampled window after
                                     // the parabola, each a plane fit of it (0 = the parabola alone)
  double subpixel_max_shift_px = 0;  // ml, ml_sgm: the steps move no disparity further than this
                                     // from the parabola's, px (occlusion edges); 0 = no limit
  int sgm_window_radius_px = 3;      // ml_sgm: the ML cost's window before aggregation
  int sgm_subpixel_radius_px = 7;  // ml_sgm: the window of the sub-pixel fit and sigma_d (as ml's:
                                   // a wider window, a finer disparity at range)
  double sgm_p1 = 0.5;             // ml_sgm: penalty of a 1 px step, in mean -log-likelihood
  double sgm_p2 = 3.0;             // ml_sgm: penalty of a larger jump
  double sgm_p2_edge_dn = 8;       // ml_sgm: where the left intensities of a path's two pixels
                                   // differ by g > this (DN), a jump costs max(P1, P2 e / g):
                                   // depth edges follow image edges; 0 = P2 everywhere
  int sgm_paths = 3;               // ml_sgm: 3 = left, right, up (SGBM_3WAY's); 5 = also
                                   // up-left and up-right (2/3 more aggregation)
  double sgm_min_margin = 0.02;      // ml_sgm: prune where the next non-adjacent minimum is this close
  bool sgm_aggregated_subpixel = true;  // ml_sgm: where the window's Gaussian term gives no
                                        // sub-pixel fit, take the aggregated sums' parabola
                                        // (sigma_d = max_sigma_px) instead of dropping the pixel
  double sgm_min_correlation = -1;  // ml_sgm: prune where the sub-pixel window's correlation at
                                    // the match, 1 - SSD / (scatter L + scatter R), is lower:
                                    // terrain outside the searched range (the rover's config
                                    // sets 0.5); -1 = off, as for pairs whose range covers all
  double min_centre_correlation = -1;  // ml, ml_sgm: drop a disparity whose small window around
                                       // the pixel (centre_radius_px) correlates less at the final
                                       // disparities, 1 - sum e^2 / (scatter L + scatter R) over
                                       // its estimated pixels: a pixel beside a depth edge takes
                                       // the edge's disparity from the wide fit window (edge
                                       // fattening); its own neighbourhood does not match there.
                                       // Flat windows pass; -1 = off
  double min_surrounding_fraction = 0;  // ml, ml_sgm: drop the disparities of a block whose 3 x 3
                                        // blocks (surrounding_block_px) hold a smaller fraction of
                                        // estimated pixels: a lone island far from any other
                                        // estimate (ground nearer than the searched reach matched
                                        // to a wrong shift); 0 = off
  int surrounding_block_px = 32;        //   the blocks' side, px
  int occlusion_edge_rows = 0;          // ml, ml_sgm: drop this many rows at the foot of a run of
                                        // estimates down a column (occlusion_edge_min_run_rows tall
                                        // or more) with a nearer estimate below it or none within
                                        // occlusion_edge_search_rows: every path comes from above,
                                        // so a farther surface's disparity runs on over the top rows
                                        // of the nearer one under it; 0 = off
  int occlusion_crest_rows = 0;         // ml, ml_sgm: the same at the head of a run up a column
                                        // (a rock's or hill's crest) with a farther estimate above
                                        // it or none: the windows carry the nearer surface's
                                        // disparity over the background just above; 0 = off
  double occlusion_crest_ratio = 1.5;   //   farther above: the head's disparity above this x
                                        //   that estimate's (and by occlusion_edge_min_jump_px)
  int occlusion_edge_min_run_rows = 12;  //   shorter runs (near ground's islands) stay
  int occlusion_edge_search_rows = 32;  //   rows below the foot looked at for the next estimate
  double occlusion_edge_ratio = 1.5;    //   nearer: a disparity above this x the foot's, and
  double occlusion_edge_min_jump_px = 4;  //   by more than this, px
  int centre_radius_px = 2;            //   that window (2r+1)^2
  double centre_min_residual_ratio = 0;  //   and only where its mean e^2 exceeds this times the
                                         //   pair's median (the noise): weak texture stays
  std::string sgm_cost = "sobel";   // ml_sgm: what the aggregated cost compares: sobel (the x
                                    // derivative clipped at +-sgm_sobel_cap, as SGBM's prefilter)
                                    // | intensity (the high-passed image the sub-pixel fit uses)
  int sgm_sobel_cap = 15;           // ml_sgm: clip of the 3x3 Sobel derivative, DN per px x 8
  std::string sgm_kernel = "auto";  // ml_sgm: auto (AVX2, else SSE4.1, where the CPU has it) |
                                    // avx2 | sse41 | baseline (the compiler's: SSE2, NEON) |
                                    // scalar (the reference; slow; the sub-pixel steps, too, one
                                    // pixel at a time); all give identical results
  int sgm_guide_level = 0;          // ml_sgm: 0 = every row searches the whole range; L = an
                                    // ml_sgm pass at 1/2^L resolution first, and each band of
                                    // rows searches only the span it found there (plus margin)
  int sgm_guide_band_rows = 64;     // ml_sgm guided: rows per band
  int sgm_guide_warmup_rows = 16;   // ml_sgm guided: rows above a band that its vertical paths
                                    // run over first (and discard), so they start settled
  int sgm_guide_margin_px = 16;     // ml_sgm guided: full-resolution px added either side of the
                                    // span
  double sgm_guide_min_coverage = 0.05;  // ml_sgm guided: a band whose coarse rows have fewer
                                         // estimates than this fraction searches the whole range
  double sgm_guide_skip_coverage = 0;  // ml_sgm guided: a band whose coarse rows have fewer
                                       // estimates than this fraction is not searched (NaN): the
                                       // guide searched its whole range and found nothing there
  double sgm_guide_outlier_fraction = 0.01;  // ml_sgm guided: the guide's estimates left out of a
                                             // band's span, half at either end (its mismatches)

  std::vector<OptionField> Fields();
  std::string Check() const;
};

struct DisparityResult {
  cv::Mat disparity;  // CV_32F, NaN where undefined
  cv::Mat sigma;      // CV_32F, px; NaN exactly where the disparity is
  std::string sigma_source;  // cost_fit (ml, ml_sgm: the parabola of their cost) | window_fit
                             // (sgbm, bm: the window's SSD at their disparity)
  int valid = 0;
  // Pixels removed, by reason; "likelihood" is ml's mean log-likelihood, ml_sgm's correlation.
  int pruned_likelihood = 0, pruned_ambiguous = 0, pruned_sigma = 0, pruned_speckle = 0,
      pruned_left_right = 0, pruned_view_border = 0, pruned_centre = 0, pruned_isolated = 0,
      pruned_occlusion_edge = 0, pruned_occlusion_crest = 0;
  double seconds = 0.0;
  // ml and ml_sgm: the stages' share of `seconds` (the prefilter and the guide pass, the matching
  // itself, the sub-pixel steps, the centre test, the speckle, isolation and occlusion filters,
  // sigma_d's terms).
  struct StageSeconds {
    double guide = 0, matching = 0, subpixel_steps = 0, centre_test = 0, filters = 0, sigma = 0;
  } stage_seconds;
  std::string kernel;  // ml_sgm: the kernel that ran (avx2, sse41, baseline or scalar)
  // ml_sgm: the (x, d) cells aggregated, as a fraction of the whole range's (guided < 1), and
  // how many bands of rows the guide narrowed.
  double searched_fraction = 1.0;
  int guided_bands = 0;
  int skipped_bands = 0;  // ml_sgm guided: bands left unsearched (sgm_guide_skip_coverage)
  std::string error;  // non-empty: nothing was computed, and why
};

/// `left`, `right`: CV_8UC1 of the same size, rectified.
DisparityResult ComputeDisparity(const cv::Mat& left, const cv::Mat& right,
                                 const DenseMatchOptions& options);

/// Rectified views carry a fill (black) where they leave their source image, and the edge of
/// that fill matches itself between the views, a rotated rectification's at a wrong disparity.
/// `left_coverage`, `right_coverage`: CV_8UC1 of the disparity's size, non-zero where the view
/// shows its source image (RectifiedViewCoverage). A disparity d at (x, y) is dropped where
/// (x, y) in the left view or (x - d, y) in the right lies within `margin_px` of a pixel that
/// is not covered (the image frame itself is not an edge). Counted in pruned_view_border.
void DropNearViewBorder(const cv::Mat& left_coverage, const cv::Mat& right_coverage, int margin_px,
                        DisparityResult* result);

/// Drops the disparities (CV_32FC1, NaN where none) of every `block_px` block whose 3 x 3 blocks,
/// within the image, hold fewer estimated pixels than `min_fraction` of their area: a lone
/// island far from any other estimate. Returns how many (ComputeDisparity's pruned_isolated).
int DropIsolatedRegions(int block_px, double min_fraction, cv::Mat* disparity);

/// Drops the occlusion_edge_rows lowest disparities (CV_32FC1, NaN where none) of each run down a
/// column that is occlusion_edge_min_run_rows tall or more and ends above a nearer surface: the
/// next row's disparity, or the next estimate's within occlusion_edge_search_rows, is larger
/// than occlusion_edge_ratio x the foot's and by occlusion_edge_min_jump_px, or there is none
/// there. A run cut by the image's last row stays. Returns how many (pruned_occlusion_edge).
int DropAboveOcclusionEdges(const DenseMatchOptions& options, cv::Mat* disparity);

/// The same up each column: drops the occlusion_crest_rows highest disparities of each run that
/// is occlusion_edge_min_run_rows tall or more and has, above its head, a farther estimate (the
/// jump as above, the other way) or none within occlusion_edge_search_rows. A run cut by the
/// image's first row stays. Returns how many (pruned_occlusion_crest).
int DropBelowOcclusionCrests(const DenseMatchOptions& options, cv::Mat* disparity);

/// The correlation of each disparity's (2 radius + 1)^2 neighbourhood at its pixels' own final
/// disparities, 1 - sum e^2 / (scatter L + scatter R) over the estimated pixels (e = L - R(x - d),
/// R resampled cubically); NaN where the disparity is, +1 where the window's scatter is below
/// 1 DN^2 a pixel (flat: nothing to test). `left`, `right`: CV_8UC1, as matched.
cv::Mat CentreCorrelation(const cv::Mat& left, const cv::Mat& right, const cv::Mat& disparity, int radius,
                          cv::Mat* mean_squared_error = nullptr);

/// The throughput mode of dataset runs: every pair of `lefts` and `rights` with the same options,
/// `pairs_at_once` at a time. With 1 it is ComputeDisparity in turn, each pair's bands spread over
/// OpenCV's threads. With more, as many threads each match whole pairs, their bands in turn (ml,
/// ml_sgm: one band each, as ComputeDisparity gives with one OpenCV thread), so that the stages
/// of a pair that run on one core leave none idle. sgbm and bm keep OpenCV's own threading. The
/// results come in the pairs' order; a pair of the wrong type or size gets its own error.
std::vector<DisparityResult> ComputeDisparities(const std::vector<cv::Mat>& lefts,
                                                const std::vector<cv::Mat>& rights,
                                                const DenseMatchOptions& options,
                                                int pairs_at_once);
/// The same with each pair's own options (a dataset's disparity ranges differ by pair); fewer
/// options than pairs is an error for every pair.
std::vector<DisparityResult> ComputeDisparities(const std::vector<cv::Mat>& lefts,
                                                const std::vector<cv::Mat>& rights,
                                                const std::vector<DenseMatchOptions>& options,
                                                int pairs_at_once);

/// The kernel ml_sgm runs for sgm_kernel `requested` on this build and CPU (auto: avx2, else
/// sse41, else baseline), or "" where it cannot run.
std::string SemiGlobalKernelFor(const std::string& requested);

/// Removes 4-connected regions smaller than `max_size` px whose neighbours differ by at most
/// `max_difference`; returns how many pixels became NaN.
int RemoveSpeckles(cv::Mat* disparity, int max_size, double max_difference);

}  // namespace wide_baseline_stereo
