#pragma once
// The SCDQEM scorer's option names, shared by config/scorer.yaml and the command line.

#include "wide_baseline_stereo/options_io.h"
#include "wide_baseline_stereo/scoring/scdqem.h"

#include <map>
#include <string>

namespace wide_baseline_stereo {

/// Sets one ScdqemOptions field from text, e.g. ("h_threshold_px", "5"). Returns "" on success,
/// else what is wrong. Unknown keys are an error.
std::string SetScdqemOption(const std::string& key, const std::string& value,
                            ScdqemOptions* options);
/// Every key SetScdqemOption accepts, with the current value of `options` as text.
std::map<std::string, std::string> ScdqemOptionValues(const ScdqemOptions& options);

/// scdqem_scorer --robust: the Lowe ratio test at 0.8 and mutual cross-checking, which keep the
/// mismatches that pull the mean AVDISC toward 0 out (docs/scdqem.md). The plain best match stays
/// the default, to compare with the paper's Table 5.
void UseRobustMatching(ScdqemOptions* options);

}  // namespace wide_baseline_stereo
