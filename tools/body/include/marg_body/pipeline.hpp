// The offline body pipeline behind marg-body: per-node recordings → the product AGOF on each
// (marg-eval's filter registry, the same core code) → each node's clock mapped to the host's
// (align.hpp; after a gap in a recording the node's filter starts again) → slerp onto one grid
// with gaps marked → sensor-to-segment calibration from the
// reference pose → ISB joint angles → joints.csv, orientations.sto, calibration.sto.
//
// Calibration (static pose, as OpenSim's IMU Placer does it): in the window
// [start_s, start_s + still_s] of the body config the subject holds the reference pose, in
// which every segment frame is parallel to the others (isb.hpp): X forward, Y up, Z right.
// Each sensor must be still there (gyro within still_gyro_dps of its window mean, orientation
// within still_deg of its window mean), or the step refuses naming the segment and the
// numbers. Heading: the base segment's sensor axis (config "heading") gives the direction the
// subject faces; every segment takes that heading in the pose (the heading alignment between
// segments). Then segment = sensor ⊗ m with m = q_sensor,pose⁻¹ ⊗ q_pose. With the heading
// correction on (PipelineOptions::heading_correction), each hinge or 2-DoF joint's child is
// then turned about the vertical by the δ its joint constraint gives (heading.hpp); the
// orientations written are the corrected ones. The live path (live.hpp) does not correct.
//
// Functional calibration (a joint's "flexion_window" in the config; elbow and knee): in that
// window the subject flexes the joint a few times while the parent segment moves too. The
// hinge axis comes out in both sensors' frames from their gyroscopes alone (hinge_axis.hpp,
// Seel et al. 2014), each signed to point to the subject's right as the pose's Z does. The
// segment frame of both segments is then built from gyro and accelerometer only: Y = the
// accelerometer's mean in the pose window (the segment's up, its inclination), Z = the axis
// made perpendicular to Y (it fixes the hinge frame, and with it the segment's heading), X =
// Y × Z. It replaces the pose's mounting of those two segments. Reported per joint: the axes,
// the fit's residual and conditioning, the flexion range seen (the gyros' relative rate about
// the axis, integrated), and how far each mounting moved from the pose's. Refused with the
// reason (error text "calibration: functional ..."): too few paired samples, too little
// flexion (range under FunctionalOptions::min_flexion_deg, or the estimator's rate bound), a
// residual too large for a hinge, or a parent that did not move enough to fix its axis.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "marg_body/align.hpp"
#include "marg_body/config.hpp"
#include "marg_body/heading.hpp"
#include "marg_body/hinge_axis.hpp"
#include "marg_host/recording.hpp"

namespace marg_body {

enum class ClockMode { Sync, Trust };

struct FunctionalOptions {
  HingeAxisOptions axis;         ///< the estimator's sample count, rate and residual limits
  double min_flexion_deg = 30.0;  ///< flexion range the window must show
  /// Smallest / largest eigenvalue of the fit's JᵀJ: below, the motion did not fix both axes
  /// (a parent held still leaves its axis free).
  double min_conditioning = 0.008;
};

/// One joint's functional calibration (pipeline.hpp's header says what it does).
struct FunctionalReport {
  std::string joint;
  bool applied = false;
  std::string reason;             ///< why not applied (a segment without data), when not
  Vec3d axis_parent = Vec3d::Zero();  ///< hinge axis in the parent's sensor frame (unit)
  Vec3d axis_child = Vec3d::Zero();   ///< in the child's
  double residual_dps = 0.0;      ///< RMS of the hinge constraint at the solution
  double conditioning = 0.0;
  double flexion_range_deg = 0.0;  ///< largest minus smallest flexion in the window
  std::size_t samples = 0;        ///< paired gyro samples in the window
  double parent_change_deg = 0.0;  ///< angle between the functional and the pose's mounting
  double child_change_deg = 0.0;
};

struct PipelineOptions {
  double rate_hz = 100.0;       ///< output grid
  double max_gap_s = 0.1;       ///< no interpolation across a longer gap
  ClockMode clock = ClockMode::Sync;
  double still_gyro_dps = 5.0;  ///< calibration pose: gyro deviation limit
  double still_deg = 2.0;       ///< calibration pose: orientation spread limit
  std::vector<std::string> filter_sets;  ///< --set KEY=VALUE for the AGOF
  /// Heading correction between adjacent segments from each hinge / 2-DoF joint (heading.hpp),
  /// applied in config joint order to the child's orientation after the pose calibration.
  /// Off by default (docs/body.md measures it in the homogeneous field and near a magnet).
  bool heading_correction = false;
  HeadingOptions heading;
  /// Functional calibration of every joint with a flexion window; false: the pose alone.
  bool functional = true;
  FunctionalOptions functional_opts;
};

struct NodeReport {
  int node = -1;
  std::string segment;
  std::string file;
  std::size_t samples = 0;
  ClockFit fit;  ///< identity fit in ClockMode::Trust
  std::vector<Gap> gaps;
  std::size_t restarts = 0;  ///< filter restarts after a recording gap longer than max_gap_s
  /// Rows fed while the filter had no orientation yet (before it initialised, at the start and
  /// after each restart): they give no output. samples = these + the rows with an orientation.
  std::size_t before_init = 0;
  double still_gyro_dps = 0.0;  ///< calibration: largest gyro deviation
  double still_deg = 0.0;       ///< calibration: largest orientation spread
  double mount_deg = 0.0;       ///< calibration: angle of the sensor-to-segment rotation
  bool present = false;         ///< false: the file had no samples
};

struct PipelineResult {
  std::vector<NodeReport> nodes;  ///< in config segment order
  std::vector<double> grid_s;
  std::vector<std::string> columns;
  std::vector<std::vector<double>> angles_deg;  ///< [row][column], NaN where not available
  std::vector<std::vector<marg::QuatT<double>>> sensor_q;  ///< [row][segment] on the grid
  std::vector<marg::QuatT<double>> pose_q;  ///< [segment] sensor orientation in the pose
  double pose_t_s = 0.0;                     ///< middle of the pose window
  double heading_deg = 0.0;  ///< direction the subject faces, from north towards west
  std::vector<HeadingReport> heading;  ///< per joint, when the heading correction is on
  std::vector<FunctionalReport> functional;  ///< per joint with a flexion window
  std::size_t samples_total = 0;
  double compute_s = 0.0;  ///< wall time of the AGOF runs, alignment, resampling, joints
  double read_s = 0.0;     ///< wall time reading the files
};

/// One node's data after its filter run, on the host clock.
struct NodeSeries {
  std::vector<double> t_host;               ///< AGOF outputs
  std::vector<marg::QuatT<double>> q;       ///< sensor → NWU
  std::vector<double> raw_t_host;           ///< every row
  std::vector<Vec3d> gyr;                   ///< every row, rad/s
  std::vector<Vec3d> acc;                   ///< every row, m/s²
};

/// The first half of the pipeline: files read, filters run, clocks fitted.
struct PreparedCapture {
  std::vector<NodeReport> nodes;
  std::vector<NodeSeries> series;  ///< config segment order
  std::size_t samples_total = 0;
  double compute_s = 0.0;
  double read_s = 0.0;
};

/// One node's AGOF as the pipeline feeds it (step 1): started again after a step of node time
/// longer than max_gap_s; every row's gyro and time go into the series, the orientation once
/// the filter has one (else the report's before_init counts it). Shared by the offline
/// pipeline and the live one (live.hpp).
class NodeFilter {
 public:
  NodeFilter();
  ~NodeFilter();
  NodeFilter(NodeFilter&&) noexcept;
  NodeFilter& operator=(NodeFilter&&) noexcept;
  /// False with a message when a filter setting (o.filter_sets) is bad.
  [[nodiscard]] bool init(const PipelineOptions& o, std::string& error);
  void feed(double node_s, double t_host, const marg_host::RecordingRow& row, NodeSeries& d, NodeReport& rep);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The reference-pose calibration (step 4) over every present node's series.
struct PoseCalibration {
  std::vector<marg::QuatT<double>> pose_q;  ///< [segment] the sensor in the pose (NaN: absent)
  std::vector<marg::QuatT<double>> mount;   ///< [segment] sensor → segment frame (NaN: absent)
  double heading_deg = 0.0;                 ///< direction the subject faces, from north towards west
  std::vector<FunctionalReport> functional;  ///< per joint with a flexion window (config order)
};
/// Fills each report's still_gyro_dps, still_deg and mount_deg; refuses (false, with the
/// segment and the numbers) a pose that was not still or not covered, a vertical heading axis,
/// or a heading segment without data.
[[nodiscard]] bool calibrate_pose(const BodyConfig& cfg, const std::vector<NodeSeries>& data,
                                  const PipelineOptions& o, std::vector<NodeReport>& nodes, PoseCalibration& out,
                                  std::string& error);
/// The functional step over a pose calibration (pipeline.hpp's header), in two halves:
/// estimate_functional_axes finds each joint's axes from its flexion window (cal.functional;
/// refuses too few samples, too little flexion, not a hinge, an undetermined axis), and
/// apply_functional_axes turns the accepted axes and the pose window's accelerometers into
/// both segments' mountings (refuses an axis near the vertical; a joint whose segments have
/// no pose calibration is marked not applied). Live, the axes are found once and applied to
/// every later pose. Errors read "calibration: functional, joint J: ...".
[[nodiscard]] bool estimate_functional_axes(const BodyConfig& cfg, const std::vector<NodeSeries>& data,
                                            const PipelineOptions& o, const std::vector<NodeReport>& nodes,
                                            PoseCalibration& cal, std::string& error);
[[nodiscard]] bool apply_functional_axes(const BodyConfig& cfg, const std::vector<NodeSeries>& data,
                                         std::vector<NodeReport>& nodes, PoseCalibration& cal, std::string& error);
/// Both halves (unless o.functional is false): replaces the mounting of both segments of every
/// joint with a flexion window and updates their reports' mount_deg.
[[nodiscard]] bool calibrate_functional(const BodyConfig& cfg, const std::vector<NodeSeries>& data,
                                        const PipelineOptions& o, std::vector<NodeReport>& nodes,
                                        PoseCalibration& cal, std::string& error);
/// Both calibration steps, as marg-body and marg-recv --body run them: the pose, then the
/// functional step.
[[nodiscard]] bool calibrate_segments(const BodyConfig& cfg, const std::vector<NodeSeries>& data,
                                      const PipelineOptions& o, std::vector<NodeReport>& nodes,
                                      PoseCalibration& out, std::string& error);
/// One instant's joint angles (degrees, BodyConfig::joint_columns() order) from the sensors'
/// orientations then (seg_q, config segment order): NaN where a segment has no value or no
/// calibration.
void joint_row(const BodyConfig& cfg, const PoseCalibration& cal, const std::vector<marg::QuatT<double>>& seg_q,
               std::vector<double>& angles_deg);

/// Node id from a file name node<ID>.csv[.gz]; -1 when it has no such form.
[[nodiscard]] int node_id_from_path(const std::string& path);

/// Runs everything but the output files. Fails with a message on: a file name without a node
/// id, a node the config does not list, two files for one node, a config segment with no
/// file, a recording or sync file that does not read, a clock fit that fails, a calibration
/// pose that was not still or not covered, a heading axis that is vertical in the pose, or
/// the base segment without data. A file with no samples is not an error: its segment is
/// absent and the joints using it are NaN (reported).
[[nodiscard]] bool run_pipeline(const BodyConfig& cfg, const std::vector<std::string>& files,
                                const PipelineOptions& o, PipelineResult& out, std::string& error);

/// The two halves of run_pipeline: reading, filtering and clock fitting; then the grid,
/// the calibration and the joint angles (so one prepared capture can be calibrated again).
[[nodiscard]] bool prepare_capture(const BodyConfig& cfg, const std::vector<std::string>& files,
                                   const PipelineOptions& o, PreparedCapture& out, std::string& error);
[[nodiscard]] bool finish_pipeline(const BodyConfig& cfg, const PreparedCapture& prep,
                                   const PipelineOptions& o, PipelineResult& out, std::string& error);

/// Writes DIR/joints.csv (t, <joint>_<angle>… in degrees, "nan" where not available),
/// DIR/orientations.sto (each sensor on the grid, column <opensim_body>_imu) and
/// DIR/calibration.sto (one row: the sensors in the calibration pose, for the IMU Placer).
[[nodiscard]] bool write_outputs(const BodyConfig& cfg, const PipelineResult& r, const std::string& dir,
                                 std::string& error);

}  // namespace marg_body
