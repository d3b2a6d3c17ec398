// Trial groups of the two datasets we score on, defined once here (from the trial names) and
// used by the markdown reports (docs/results.md) and by marg-tune's leave-one-group-out
// cross-validation (docs/agof-tuning.md).
// - BROAD (Laidig et al. 2021): the motion/disturbance class of the trial name:
//   "01_undisturbed_slow_rotation_A" → "slow rotation". The 16 shared trials fall in 8 groups:
//   slow rotation 01 02 04, fast rotation 06 08, slow translation 10 12, fast translation 15 18,
//   combined 21, tapping and vibration 24 26, stationary magnet 28 30, attached magnet 32 34.
// - TYREX (Michel et al. 2018): "<User>_<Device>_<Dist|NoDist>_<Motion>" → the motion, e.g.
//   "Jakob_iPhone4S_Dist_BackPocket" → "back pocket" (8 motions).
// A name of neither form is its own group (dataset Other).
#pragma once

#include <string>
#include <vector>

namespace marg_eval {

enum class Dataset { Broad, Tyrex, Other };

[[nodiscard]] Dataset dataset_of(const std::string& trial);
[[nodiscard]] const char* dataset_name(Dataset d);  ///< "BROAD", "TYREX", "other"

/// The trial's group (see above).
[[nodiscard]] std::string group_of(const std::string& trial);

/// Whether the trial is recorded under a magnetic or mechanical disturbance (BROAD: the
/// "disturbed" trials, 24 and up; TYREX: "Dist").
[[nodiscard]] bool is_disturbed(const std::string& trial);

/// The groups of `trials` in the datasets' documented order (then any others, by first
/// appearance), each with its trials in input order.
struct TrialGroup {
  std::string name;
  std::vector<std::string> trials;
};
[[nodiscard]] std::vector<TrialGroup> group_trials(const std::vector<std::string>& trials);

}  // namespace marg_eval
