// Scoring orientation estimates against a recording's truth (BROAD's metric plus RMS
// roll/pitch/yaw), running registered filters over recordings, and doing that for many
// recordings in parallel (one recording per worker: loaded once, then every filter on it).
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "marg_eval/filters.hpp"
#include "marg_host/metrics.hpp"
#include "marg_host/recording.hpp"

namespace marg_eval {

/// A recording loaded and prepared once for any number of filters.
struct Trial {
  marg_host::Recording rec;
  std::vector<marg::MargSample> samples;  ///< as the cores see them (µs stamps, mag_fresh)
  std::vector<marg_host::Quatd> truth;    ///< sensor→NWU, NaN where the reference is missing
  std::vector<unsigned char> counted;     ///< marg_host::counts() per sample
  std::size_t n_counted = 0;
  double period_s = 0.0;  ///< median sample period
};

/// Loads `path`. A recording without truth, or with no sample that counts, is an error
/// (there is nothing to score against).
/// transform (may be empty) changes the rows before the trial is prepared (--calibration).
using RecordingTransform = std::function<void(marg_host::Recording&)>;
[[nodiscard]] bool load_trial(const std::string& path, Trial& out, std::string& error,
                              const RecordingTransform& transform = {});

/// Prepares an already loaded recording (tests build recordings in memory).
[[nodiscard]] bool prepare_trial(marg_host::Recording rec, Trial& out, std::string& error);

/// One filter (or estimate file) on one trial.
struct Score {
  marg_host::SampleError rms;     ///< degrees; NaN when nothing was scored
  std::size_t n_scored = 0;       ///< counted samples with an estimate
  std::size_t n_counted = 0;      ///< samples that count (finite truth, movement = 1)
  /// counted samples without an estimate (filter not yet initialised, or no estimate row)
  [[nodiscard]] std::size_t n_missing() const { return n_counted - n_scored; }
};

/// Orientation estimates per sample, sensor→NWU; NaN where there is none.
using Estimates = std::vector<marg_host::Quatd>;

[[nodiscard]] Score score_estimates(const Trial& trial, const Estimates& est);

/// Runs a filter from the first sample over the whole trial (it initialises itself from the
/// first valid accelerometer/magnetometer pair); NaN before it is initialised.
[[nodiscard]] Estimates run_filter(const Trial& trial, const FilterConfig& filter);

/// Decimated traces for plots: Euler angles (deg) of the truth and of each estimate at every
/// stride-th sample, and each estimate's total error (deg) as the RMS over the stride samples
/// a point stands for (NaN where the truth is missing throughout).
struct TraceSeries {
  std::string label;
  std::vector<float> roll, pitch, yaw, total;
};
struct TrialTrace {
  std::string trial;
  std::size_t stride = 1;  ///< every stride-th sample is a point
  std::vector<double> t;
  TraceSeries truth;
  std::vector<TraceSeries> estimates;
};

/// Starts a trace with at most about `max_points` points (stride chosen from the length).
[[nodiscard]] TrialTrace start_trace(const Trial& trial, std::size_t max_points = 2000);
void add_to_trace(TrialTrace& trace, const Trial& trial, const std::string& label,
                  const Estimates& est);

/// Writes estimates as `t,qw,qx,qy,qz` rows (the --estimate format), skipping samples
/// without one.
[[nodiscard]] bool write_estimates(const std::string& path, const Trial& trial,
                                   const Estimates& est, std::string& error);

/// Expands command-line inputs: a file as given, a directory as its *.csv / *.csv.gz,
/// sorted by name. A file found in a folder whose header is not a recording's (no t, gyr_x,
/// acc_x, mag_x columns: e.g. BROAD's reference_*.csv beside the trials) is left out, with a
/// line in `notes`; a file named on the command line is always kept (and fails if broken).
[[nodiscard]] bool expand_inputs(const std::vector<std::string>& args,
                                 std::vector<std::string>& files, std::vector<std::string>& notes,
                                 std::string& error);

/// Whether the file's first header line names the columns every recording has.
[[nodiscard]] bool looks_like_recording(const std::string& path);

struct BatchOptions {
  std::vector<std::string> files;
  std::vector<const FilterConfig*> filters;
  unsigned jobs = 0;          ///< 0 = the hardware's concurrency
  std::string plot_dir;       ///< empty = no plots
  std::string estimate_dir;   ///< empty = do not write estimate files
  RecordingTransform transform;  ///< applied to each recording after loading (may be empty)
  /// Called (under a lock) after each trial, with the number done, the total and its name.
  std::function<void(std::size_t, std::size_t, const std::string&)> on_trial_done;
};

struct BatchResult {
  std::vector<std::string> trials;           ///< names, in input order
  std::vector<std::vector<Score>> scores;    ///< [trial][filter]
};

/// Runs every filter over every file. On any error (unreadable file, no truth, plot failed)
/// returns false with every failing file's message, in input order.
[[nodiscard]] bool run_batch(const BatchOptions& opt, BatchResult& out, std::string& error);

/// Mean over trials of each filter's per-trial RMSE (BROAD's plain mean).
[[nodiscard]] std::vector<marg_host::SampleError> mean_over_trials(const BatchResult& r,
                                                                    std::size_t n_filters);

}  // namespace marg_eval
