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

}  // namespace wide_baseline_stereo
