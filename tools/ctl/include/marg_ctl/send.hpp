// marg-ctl --send: a calibration file (docs/calibration.md, what marg-calibrate writes) as the
// `cal set` commands that load it into a node.
#pragma once

#include <string>
#include <vector>

namespace marg_ctl {

/// The commands for every part whose status is "ok" (and the mountings), in the order
/// mounting, gyro, acc, mag. false with err ("FILE: field ...") on a malformed file or when
/// no part is usable.
[[nodiscard]] bool calibration_commands(const std::string& path, std::vector<std::string>& out,
                                        std::string& err);

}  // namespace marg_ctl
