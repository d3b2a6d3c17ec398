// Several nodes on one time base (clock.hpp: each node's clock mapped to the host's), and
// onto one time grid.
//
// Resampling: slerp between the two samples around each grid instant, only where they are
// at most max_gap_s apart; a grid instant inside a longer gap, or outside the node's data,
// gets NaN (a marked gap), never an interpolated value.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "marg/conventions.hpp"
#include "marg_body/clock.hpp"

namespace marg_body {

struct Gap {
  double from_s = 0.0;  ///< last sample before the gap
  double to_s = 0.0;    ///< first sample after it
};

/// Slerps (t, q) (t increasing, q unit) onto grid; NaN where a gap is longer than max_gap_s
/// or outside [t.front(), t.back()]. Gaps longer than max_gap_s are appended to *gaps.
[[nodiscard]] std::vector<marg::QuatT<double>> resample_slerp(const std::vector<double>& t,
                                                              const std::vector<marg::QuatT<double>>& q,
                                                              const std::vector<double>& grid,
                                                              double max_gap_s, std::vector<Gap>* gaps);

/// Slerp between unit quaternions (the shorter way), u in [0, 1].
[[nodiscard]] marg::QuatT<double> slerp(const marg::QuatT<double>& a, const marg::QuatT<double>& b, double u);

}  // namespace marg_body
