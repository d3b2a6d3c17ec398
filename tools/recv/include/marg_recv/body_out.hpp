// marg-recv --body CONFIG --body-out FILE: joint angles while the streams come in. Frames that
// carry the raw block go, with their time on the receiver's clock (the live clock map), into
// marg_body::LiveBody (the offline pipeline's steps, marg_body/live.hpp); the rows it gives
// are appended to FILE (marg-body's joints.csv columns) and flushed once a second. The
// calibration's outcome prints once (per segment: stillness and mounting angle, or the
// refusal with its reason, as marg-body prints them); the summary line counts the rows and
// every sample left out (an unknown node, node time not increasing, late for its rows, frames
// without the raw block) and those the live map's refit put before the one before (kept, 1 µs
// after it). json() is the live page's view of it (the `body` event, issue 13): the guided
// pose step (waiting, hold, accepted or refused with marg-body's reason; calibrate_now() starts
// another pose window at run time, the page's "calibrate now"), the model's
// segments and joints, and the last row that went out with each segment's orientation.
// history_json() is the page's joint-angle plots' start (the `bodyhistory` event): the rows of
// the last kPlotS seconds on the 0.1 s grid.
#pragma once

#include <cstdio>
#include <deque>
#include <string>
#include <vector>

#include "marg_body/config.hpp"
#include "marg_body/live.hpp"
#include "marg_recv/stream.hpp"

namespace marg_recv {

class BodyOutput {
 public:
  BodyOutput() = default;
  ~BodyOutput();
  BodyOutput(const BodyOutput&) = delete;
  BodyOutput& operator=(const BodyOutput&) = delete;

  /// Reads the body config (errors name file:line) and creates out_path; false with a message.
  [[nodiscard]] bool open(const std::string& config_path, const std::string& out_path, double max_gap_s,
                          std::string& error);
  /// A good frame and its time on the receiver's clock.
  void on_sample(const Sample& s, double t_host);
  /// Rows due at receiver time now go out.
  void poll(double now);
  /// Pushes the rows to disk (once a second).
  void flush();
  /// The end of the streams: the rest goes out; the file is closed (false: a write failed).
  [[nodiscard]] bool finish();
  /// "marg-recv: body: ..." lines for the summary.
  void print_summary() const;
  /// A pose window at now + in_s (the page's "calibrate now"); false with a reason (the window
  /// running is not decided yet, or in_s is not within 0 … 60 s).
  [[nodiscard]] bool calibrate_now(double now, double in_s, std::string& error);
  /// Refused with no calibration accepted (marg-recv's exit status 3).
  [[nodiscard]] bool refused() const { return body_.refused() && !body_.calibrated(); }
  /// The live page's `body` event at receiver time now (JSON; numbers as --body-out writes them).
  [[nodiscard]] std::string json(double now) const;
  /// The `bodyhistory` event: {"rows":[[t, angle...],...]}, the rows that went out in the last
  /// kPlotS seconds (up to the last row's t) whose t is a multiple of 0.1 s, with --body-out's
  /// digits (null where not available).
  [[nodiscard]] std::string history_json() const;
  static constexpr double kPlotS = 10.0;

 private:
  void write(const std::vector<marg_body::LiveRow>& rows);
  void report_calibration(bool ok, const std::string& error);
  marg_body::BodyConfig cfg_;
  marg_body::LiveBody body_;
  std::FILE* out_ = nullptr;
  std::string out_path_;
  std::string refusal_;             ///< the last calibration's refusal, as printed ("" once accepted)
  marg_body::LiveRow last_;         ///< the last row that went out (t_s < 0: none yet)
  std::deque<marg_body::LiveRow> plot_;  ///< history_json()'s rows (without segment_q)
  std::size_t reported_ = 0;  ///< calibration attempts printed
  bool write_failed_ = false;
  std::size_t no_raw_ = 0;
};

}  // namespace marg_recv
