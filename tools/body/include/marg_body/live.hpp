// Joint angles while the streams come in (marg-recv --body): the offline pipeline's steps
// (pipeline.hpp) on samples as they arrive, each already on the receiver's clock (the live
// clock map): per node the product AGOF (started again after a gap in node time longer than
// max_gap_s), the calibration (the static pose, and the first time the functional step of
// every joint with a flexion window: pipeline.hpp) once its windows have passed, then one row of
// joint angles per grid instant (multiples of 1/rate_hz), slerped as the offline grid is and
// empty (NaN) in a gap or where a segment has no data. A row goes out when every node with
// data has reached it, or wait_s after it when one has not (a stalled or silent node: its
// joints are empty there, the others go on); its samples that come later are counted late.
// The pose window is the config's at first; request_pose() starts another at run time (the live
// page's "calibrate now"): its samples are kept aside as they come, and once every node's data
// has passed it the calibration runs on them. Accepted, it holds from the next row on; refused,
// the calibration before it (if any) goes on, and without one the held data is let go until a
// window is requested again.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "marg_body/config.hpp"
#include "marg_body/pipeline.hpp"
#include "marg_host/recording.hpp"

namespace marg_eval {
class FilterRun;
}

namespace marg_body {

/// A flexion window's progress as its samples come (the live page's guide; the functional
/// step itself decides from the gyros once the window has passed): the largest turn of the
/// child's sensor against the parent's since the window began, and the flexions counted (a
/// turn past 2/3 of FunctionalOptions::min_flexion_deg, then back under half that).
struct FlexionProgress {
  double seen_deg = 0.0;
  int flexions = 0;
  bool bent = false;
  bool started = false;
  marg::QuatT<double> rel0 = marg::QuatT<double>(1.0, 0.0, 0.0, 0.0);  ///< parent⁻¹ ⊗ child at the start
};

struct LiveRow {
  double t_s = 0.0;                ///< receiver seconds
  std::vector<double> angles_deg;  ///< BodyConfig::joint_columns() order, NaN where not available
  /// Per segment (config order): the segment frame (ISB: X forward, Y up, Z right) → NWU, the
  /// sensor's orientation then ⊗ its mounting rotation from the pose; NaN where not available.
  std::vector<marg::QuatT<double>> segment_q;
};

class LiveBody {
 public:
  LiveBody();
  ~LiveBody();
  LiveBody(const LiveBody&) = delete;
  LiveBody& operator=(const LiveBody&) = delete;

  /// False with a message when a filter setting (o.filter_sets) or the rate is bad.
  [[nodiscard]] bool init(const BodyConfig& cfg, const PipelineOptions& o, double wait_s, std::string& error);
  /// One sample of a node: its node time (s, unwrapped), its time on the receiver's clock, the
  /// raw values. A node the config does not list is counted (unknown_samples) and ignored, as is
  /// a sample not later in node time than the one before (a restarted node: stale_samples). A
  /// sample that the live map, refitted, put before the one before on the receiver's clock is
  /// placed 1 µs after it (stepped_back_samples).
  void add(int node, double node_s, double t_host, const marg_host::RecordingRow& row);
  /// The rows that are due at receiver time now (appended to out). Before the first pose window
  /// has passed and been accepted there are none. Once every node's data has passed a window
  /// the calibration runs: false when it refused (error says why, as marg-body's would).
  [[nodiscard]] bool poll(double now, std::vector<LiveRow>& out, std::string& error);
  /// The end of the streams: everything still held goes out (calibrating first if there has
  /// been no calibration and a window is pending; a pending re-calibration is dropped).
  [[nodiscard]] bool finish(std::vector<LiveRow>& out, std::string& error);
  /// A new pose window [start_s, start_s + the config's still_s] in receiver seconds, replacing
  /// one that has not started. False with a reason when start_s is before now (its samples
  /// were not kept) or not finite, or when a window has started and not been decided.
  [[nodiscard]] bool request_pose(double now, double start_s, std::string& error);

  [[nodiscard]] bool calibrated() const { return calibrated_; }
  /// The last calibration attempt was refused (calibrated() may still hold an earlier one).
  [[nodiscard]] bool refused() const { return refused_; }
  [[nodiscard]] bool pose_pending() const { return pose_pending_; }
  [[nodiscard]] double pose_start_s() const { return pose_start_s_; }  ///< the pending or last window
  [[nodiscard]] double pose_end_s() const { return pose_start_s_ + cfg_.still_s; }
  /// When the pending calibration runs: the pose window's end, or for the first one with
  /// flexion windows in the config (the functional step) the last of their ends if later.
  [[nodiscard]] double calibration_due_s() const;
  /// The functional step (the config's flexion windows) has not run yet.
  [[nodiscard]] bool functional_pending() const { return !functional_done_ && o_.functional; }
  /// Per joint (config order): its flexion window's progress (FlexionProgress).
  [[nodiscard]] const std::vector<FlexionProgress>& flexion_progress() const { return flex_; }
  /// Per joint with a flexion window, the functional step's report once it has run (axes,
  /// residual, flexion range seen, how far the mountings moved from the pose's; not applied
  /// with the reason when refused). Its axes are applied to every later pose too.
  [[nodiscard]] const std::vector<FunctionalReport>& functional() const { return cal_.functional.empty() ? functional_ : cal_.functional; }
  [[nodiscard]] std::size_t poses_accepted() const { return accepted_; }
  [[nodiscard]] std::size_t poses_refused() const { return refusals_; }
  [[nodiscard]] double heading_deg() const { return cal_.heading_deg; }
  /// Per segment (config order): samples, restarts, rows before init, the pose's numbers.
  [[nodiscard]] const std::vector<NodeReport>& nodes() const { return reports_; }
  [[nodiscard]] std::size_t unknown_samples() const { return unknown_; }
  [[nodiscard]] std::size_t stale_samples() const { return stale_; }
  [[nodiscard]] std::size_t stepped_back_samples() const { return stepped_back_; }
  [[nodiscard]] std::size_t late_samples() const { return late_; }
  [[nodiscard]] std::size_t rows() const { return rows_; }

 private:
  struct Node;
  bool calibrate(std::string& error);
  void track_flexion(std::size_t seg, double t_host);
  void emit_until(double t_end, std::vector<LiveRow>& out);

  BodyConfig cfg_;
  PipelineOptions o_;
  double wait_s_ = 0.2;
  std::vector<std::unique_ptr<Node>> nodes_;
  std::vector<NodeReport> reports_;
  PoseCalibration cal_;
  bool calibrated_ = false;
  bool refused_ = false;
  bool pose_pending_ = true;   ///< a window waits for its decision (at first the config's)
  double pose_start_s_ = 0.0;  ///< receiver seconds
  std::size_t accepted_ = 0, refusals_ = 0;
  bool functional_done_ = false;  ///< the functional step has run (accepted or refused)
  std::vector<FlexionProgress> flex_;
  std::vector<FunctionalReport> functional_;
  long next_k_ = 0;  ///< the next grid instant, k / rate_hz
  bool have_k_ = false;
  double emitted_until_ = -1e300;  ///< the last row that went out
  std::size_t unknown_ = 0, stale_ = 0, stepped_back_ = 0, late_ = 0, rows_ = 0;
};

}  // namespace marg_body
