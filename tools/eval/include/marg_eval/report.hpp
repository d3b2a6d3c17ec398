// Output of marg-eval: the readable table, the --csv rows, and the markdown tables of
// docs/results.md built from those rows and BROAD's published reference results.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "marg_eval/evaluate.hpp"
#include "marg_eval/groups.hpp"

namespace marg_eval {

/// Per trial and filter: samples scored and the six RMSEs, then the mean per filter.
void print_table(std::ostream& out, const BatchResult& r, const std::vector<std::string>& filters);

/// `trial,filter,total_deg,heading_deg,inclination_deg,roll_deg,pitch_deg,yaw_deg` rows, then
/// one row per filter with trial `mean`.
void print_csv(std::ostream& out, const BatchResult& r, const std::vector<std::string>& filters);

/// One row of a --csv file.
struct ResultRow {
  std::string trial, filter;
  marg_host::SampleError e;
};

/// Reads --csv output (mean rows are skipped: the formatter recomputes means).
[[nodiscard]] bool read_results_csv(const std::string& path, std::vector<ResultRow>& rows,
                                    std::string& error);

/// The markdown tables for docs/results.md: per-trial total / heading / inclination RMSE of
/// every filter beside the published Madgwick and VQF values (reference_madgwick_mahony.csv
/// and reference_vqf.csv in `reference_dir`; skipped when absent), the group table
/// (undisturbed vs disturbed), RMS roll/pitch/yaw means, the gda-xio vs Madgwick check and
/// the settings of each filter.
[[nodiscard]] bool format_markdown(const std::vector<ResultRow>& rows,
                                   const std::string& reference_dir, std::ostream& out,
                                   std::string& error);

}  // namespace marg_eval
