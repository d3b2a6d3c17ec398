// marg-body --plot DIR: one picture per joint of its angles over time, drawn by gnuplot from
// the joints.csv the pipeline wrote (marg_eval's gnuplot runner, shared with marg-eval --plot).
#pragma once

#include <string>
#include <vector>

#include "marg_body/config.hpp"

namespace marg_body {

/// Writes DIR/<joint>.png (pngcairo) for every joint of the config: each of its angle columns
/// of joints_csv (degrees; `nan` cells are gaps in the line) against t. `written` gets the
/// paths. False with a message when gnuplot is missing (what to install) or fails.
[[nodiscard]] bool plot_joints(const BodyConfig& cfg, const std::string& joints_csv, const std::string& dir,
                               std::vector<std::string>& written, std::string& error);

}  // namespace marg_body
