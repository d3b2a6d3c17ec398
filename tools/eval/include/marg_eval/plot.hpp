// Per-trial pictures: the decimated traces are written as a whitespace data file plus a
// gnuplot script (pngcairo terminal), and gnuplot draws DIR/<trial>.png. gnuplot comes from
// Debian's gnuplot-nox (tools/deps.sh); MARG_GNUPLOT may name another binary.
#pragma once

#include <string>

#include "marg_eval/evaluate.hpp"

namespace marg_eval {

/// The gnuplot binary to run: $MARG_GNUPLOT, or "gnuplot" found on PATH. False with a
/// message saying what to install when there is none.
[[nodiscard]] bool find_gnuplot(std::string& binary, std::string& error);

/// A gnuplot string literal in single quotes (a quote written twice).
[[nodiscard]] std::string gp_quote(const std::string& s);

/// Writes script_text to base.gp and runs gnuplot on it (its output into base.gnuplot.log);
/// both files are removed after a successful run and kept, named in the error with gnuplot's
/// output, when it fails. `output` names what the script draws, for the message. Shared by
/// marg-eval --plot and marg-body --plot.
[[nodiscard]] bool run_gnuplot(const std::string& base, const std::string& script_text, const std::string& output,
                               std::string& error);

/// Draws DIR/<trial>.png: roll, pitch and yaw of every estimate against the truth, and each
/// estimate's total error over time. The data and script files are removed after a
/// successful run (kept, and named in the error, when gnuplot fails).
[[nodiscard]] bool plot_trace(const std::string& dir, const TrialTrace& trace, std::string& error);

}  // namespace marg_eval
