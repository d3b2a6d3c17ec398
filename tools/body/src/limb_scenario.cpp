// The upper-limb-reach scenario (limb_scenario.hpp): chain kinematics, mounting, per-node
// clocks, and the sensor error models of marg_scenario applied per node.
#include "marg_body/limb_scenario.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <memory>

#include "marg_body/config.hpp"
#include "marg_host/recording.hpp"
#include "marg_scenario/magnetic.hpp"
#include "marg_scenario/rng.hpp"
#include "marg_scenario/sensor_model.hpp"
#include "marg_scenario/trajectory.hpp"

namespace marg_body {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kHold = 4.0;  // still reference pose at the start
constexpr double kRamp = 2.0;  // envelope rise and fall
constexpr double kHeadingDeg = 25.0;  // the subject faces 25° west of magnetic north
constexpr int kNodes = 4;
constexpr double kFlexCycle = 2.5;  // one calibration flexion
constexpr double kFlexPause = 0.5;  // still between the flexions and the movement

const char* kBodyJson = R"json({
  "name": "upper-limb-reach (right arm)",
  "segments": [
    {"name": "thorax", "node": 1, "opensim_body": "torso"},
    {"name": "upper_arm_r", "node": 2, "side": "right", "opensim_body": "humerus_r"},
    {"name": "forearm_r", "node": 3, "side": "right", "opensim_body": "radius_r"},
    {"name": "hand_r", "node": 4, "side": "right", "opensim_body": "hand_r"}
  ],
  "joints": [
    {"name": "shoulder_r", "type": "shoulder", "kind": "ball", "parent": "thorax", "child": "upper_arm_r"},
    {"name": "elbow_r", "type": "elbow", "kind": "2dof", "parent": "upper_arm_r", "child": "forearm_r"},
    {"name": "wrist_r", "type": "wrist", "kind": "2dof", "parent": "forearm_r", "child": "hand_r"}
  ],
  "heading": {"segment": "thorax", "axis": "+z"},
  "calibration": {"start_s": 1.0, "still_s": 2.0}
}
)json";

double smooth01(double s) {
  if (s <= 0.0) return 0.0;
  if (s >= 1.0) return 1.0;
  return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
}

/// The phases: the pose (0 … kHold), the calibration flexions if any (kFlexCycle each, then
/// kFlexPause still), the movement.
struct Timing {
  double motion_s = 40.0;
  int flexions = 0;
  double pose_axial_deg = 0.0;
  [[nodiscard]] double flex_s() const { return flexions > 0 ? kFlexCycle * flexions : 0.0; }
  [[nodiscard]] double move_start() const { return kHold + (flexions > 0 ? flex_s() + kFlexPause : 0.0); }
  [[nodiscard]] double duration() const { return move_start() + motion_s + 2.0 * kRamp; }
};

Timing timing_of(const LimbScenarioOptions& o) {
  Timing t;
  t.motion_s = o.motion_s;
  t.flexions = o.calib_flexions;
  t.pose_axial_deg = o.pose_axial_deg;
  return t;
}

double envelope(double t, const Timing& tm) {
  const double t0 = tm.move_start();
  return smooth01((t - t0) / kRamp) * smooth01((t0 + tm.motion_s + kRamp - t) / kRamp);
}

Mat3d from_columns(const Vec3d& x, const Vec3d& y, const Vec3d& z) {
  Mat3d m;
  m.col(0) = x;
  m.col(1) = y;
  m.col(2) = z;
  return m;
}

/// Segment axes → earth for a subject facing magnetic north: X north, Y up, Z east (= −y).
Mat3d body_frame() {
  return axis_rotation(2, kHeadingDeg * kDeg) * from_columns(Vec3d::UnitX(), Vec3d::UnitZ(), -Vec3d::UnitY());
}

struct ChainState {
  Mat3d r[4];       // segment → earth
  Vec3d sensor_p[4];  // sensor positions, earth, m
  double slide_rad = 0.0;  // drives the skin slide (the elbow's or knee's flexion)
  double activity = 0.0;  // the movement envelope, 0 still … 1
};

ChainState chain(double t, const Timing& tm) {
  const double e = envelope(t, tm);
  const double tau = t - tm.move_start();
  const double w = 2.0 * kPi;
  ChainState c;
  c.activity = e;
  c.r[0] = body_frame() * compose({2, 0, 1}, Vec3d(4.0 * std::sin(w * 0.10 * tau), 3.0 * std::sin(w * 0.07 * tau),
                                                   5.0 * std::sin(w * 0.05 * tau)) * (e * kDeg));
  Vec3d shoulder(e * (30.0 + 35.0 * std::sin(w * 0.05 * tau)) * kDeg,
                 e * (40.0 - 30.0 * std::cos(w * 0.09 * tau)) * kDeg,
                 e * 25.0 * std::sin(w * 0.07 * tau) * kDeg);
  if (tm.pose_axial_deg != 0.0) shoulder[2] += (1.0 - e) * tm.pose_axial_deg * kDeg;
  double flex_deg = e * 70.0 * (1.0 - std::cos(w * 0.20 * tau));
  // The calibration flexions: the elbow 0–100° and back per cycle, pronation held, while the
  // upper arm swings forward and back (about its Z), sideways (about its X) and turns about
  // its long axis (a parent held still, or turning about one axis only, leaves its hinge axis
  // poorly determined); every term starts and ends at rest.
  const double tf = t - kHold;
  double swing_deg = 0.0, side_deg = 0.0;
  if (tm.flexions > 0 && tf > 0.0 && tf < tm.flex_s()) {
    const double win = 0.5 * (1.0 - std::cos(w * tf / tm.flex_s()));
    shoulder[2] += 20.0 * win * std::sin(w * tf / 1.9) * kDeg;
    swing_deg = 25.0 * win * std::sin(w * tf / 3.1);
    side_deg = 15.0 * win * std::sin(w * tf / 2.3);
    flex_deg += 50.0 * (1.0 - std::cos(w * tf / kFlexCycle));
    c.activity = std::max(c.activity, win);
  }
  c.r[1] = c.r[0] * joint_rotation(JointType::Shoulder, Side::Right, shoulder);
  if (swing_deg != 0.0 || side_deg != 0.0)
    c.r[1] = c.r[1] * axis_rotation(2, swing_deg * kDeg) * axis_rotation(0, side_deg * kDeg);
  c.slide_rad = flex_deg * kDeg;
  const Vec3d elbow(c.slide_rad, 0.0, e * (55.0 - 65.0 * std::cos(w * 0.13 * tau)) * kDeg);
  c.r[2] = c.r[1] * joint_rotation(JointType::Elbow, Side::Right, elbow);
  const Vec3d wrist(e * 25.0 * std::sin(w * 0.17 * tau) * kDeg, e * 10.0 * std::sin(w * 0.23 * tau) * kDeg, 0.0);
  c.r[3] = c.r[2] * joint_rotation(JointType::Wrist, Side::Right, wrist);

  const Vec3d pelvis(0.0, 0.0, 1.0);
  const Vec3d shoulder_p = pelvis + c.r[0] * Vec3d(0.0, 0.45, 0.18);
  const Vec3d elbow_p = shoulder_p + c.r[1] * Vec3d(0.0, -0.30, 0.0);
  const Vec3d wrist_p = elbow_p + c.r[2] * Vec3d(0.0, -0.26, 0.0);
  c.sensor_p[0] = pelvis + c.r[0] * Vec3d(0.12, 0.35, 0.0);
  c.sensor_p[1] = shoulder_p + c.r[1] * Vec3d(0.0, -0.15, 0.045);
  c.sensor_p[2] = elbow_p + c.r[2] * Vec3d(0.0, -0.18, 0.035);
  c.sensor_p[3] = wrist_p + c.r[3] * Vec3d(-0.02, -0.06, 0.0);
  return c;
}

/// Nominal sensor axes in segment coordinates (columns: sensor x, y, z).
Mat3d limb_nominal_mount(int i) {
  const Vec3d X = Vec3d::UnitX(), Y = Vec3d::UnitY(), Z = Vec3d::UnitZ();
  switch (i) {
    case 0: return from_columns(Y, Z, X);     // sternum: z forward, x up
    case 3: return from_columns(-Y, Z, -X);   // back of the hand: z dorsal, x distal
    default: return from_columns(-Y, X, Z);   // lateral upper arm / forearm: z lateral, x distal
  }
}

// ---- gait-knee: pelvis → thigh → shank → foot (right leg), walking on a treadmill ----

const char* kGaitJson = R"json({
  "name": "gait-knee (right leg, treadmill)",
  "segments": [
    {"name": "pelvis", "node": 1, "opensim_body": "pelvis"},
    {"name": "thigh_r", "node": 2, "side": "right", "opensim_body": "femur_r"},
    {"name": "shank_r", "node": 3, "side": "right", "opensim_body": "tibia_r"},
    {"name": "foot_r", "node": 4, "side": "right", "opensim_body": "calcn_r"}
  ],
  "joints": [
    {"name": "hip_r", "type": "hip", "kind": "ball", "parent": "pelvis", "child": "thigh_r"},
    {"name": "knee_r", "type": "knee", "kind": "2dof", "parent": "thigh_r", "child": "shank_r"},
    {"name": "ankle_r", "type": "ankle", "kind": "2dof", "parent": "shank_r", "child": "foot_r"}
  ],
  "heading": {"segment": "pelvis", "axis": "+z"},
  "calibration": {"start_s": 1.0, "still_s": 2.0}
}
)json";

constexpr double kStride = 1.1;  // s per gait cycle

/// A bump of height 1 at gait phase mu (0…1, periodic), width sigma.
double phase_bump(double phase, double mu, double sigma) {
  const double d = phase - mu - std::round(phase - mu);
  return std::exp(-0.5 * d * d / (sigma * sigma));
}

ChainState gait_chain(double t, const Timing& tm) {
  const double e = envelope(t, tm);
  const double ph = (t - tm.move_start()) / kStride;
  const double w = 2.0 * kPi;
  ChainState c;
  c.activity = e;
  // Pelvis: tilt (about Z) at twice the stride rate, obliquity and rotation at the stride rate.
  c.r[0] = body_frame() * compose({2, 0, 1}, Vec3d(2.0 * std::sin(2.0 * w * ph), 4.0 * std::sin(w * ph),
                                                   5.0 * std::cos(w * ph)) * (e * kDeg));
  // Hip flexion +30…−10°, a little adduction and rotation.
  const Vec3d hip(10.0 + 20.0 * std::cos(w * ph), 5.0 * std::sin(w * ph + 0.3), 5.0 * std::sin(w * ph + 1.0));
  // Knee: the loading response (~15°) and the swing (~65°); rotation ±5°; no varus (2 DoF).
  double knee_flex = e * (3.0 + 12.0 * phase_bump(ph, 0.15, 0.07) + 60.0 * phase_bump(ph, 0.72, 0.1));
  // The calibration flexions (as the arm's): the knee 0–100° and back per cycle while the
  // thigh swings in flexion and abduction and turns about its long axis, from rest to rest.
  Vec3d hip_cal = Vec3d::Zero();
  const double tf = t - kHold;
  if (tm.flexions > 0 && tf > 0.0 && tf < tm.flex_s()) {
    const double win = 0.5 * (1.0 - std::cos(w * tf / tm.flex_s()));
    hip_cal = Vec3d(25.0 * std::sin(w * tf / 3.1), 12.0 * std::sin(w * tf / 2.3), 15.0 * std::sin(w * tf / 1.9)) * win;
    knee_flex += 50.0 * (1.0 - std::cos(w * tf / kFlexCycle));
    c.activity = std::max(c.activity, win);
  }
  c.r[1] = c.r[0] * joint_rotation(JointType::Hip, Side::Right, hip * (e * kDeg) + hip_cal * kDeg);
  c.slide_rad = knee_flex * kDeg;
  c.r[2] = c.r[1] * joint_rotation(JointType::Knee, Side::Right,
                                   Vec3d(knee_flex, 0.0, e * 5.0 * std::sin(w * ph + 0.5)) * kDeg);
  // Ankle: dorsiflexion in stance (8°), plantarflexion at push-off (~13°); inversion ±4°.
  const Vec3d ankle(8.0 * phase_bump(ph, 0.45, 0.12) - 16.0 * phase_bump(ph, 0.63, 0.05), 4.0 * std::sin(w * ph),
                    0.0);
  c.r[3] = c.r[2] * joint_rotation(JointType::Ankle, Side::Right, ankle * (e * kDeg));

  // On a treadmill: the pelvis bobs 2 cm twice per stride and stays in place.
  const Vec3d pelvis(0.0, 0.0, 0.95 + e * 0.01 * std::cos(2.0 * w * ph));
  const Vec3d hip_p = pelvis + c.r[0] * Vec3d(0.0, -0.08, 0.09);
  const Vec3d knee_p = hip_p + c.r[1] * Vec3d(0.0, -0.42, 0.0);
  const Vec3d ankle_p = knee_p + c.r[2] * Vec3d(0.0, -0.40, 0.0);
  c.sensor_p[0] = pelvis + c.r[0] * Vec3d(0.13, 0.0, 0.0);
  c.sensor_p[1] = hip_p + c.r[1] * Vec3d(0.0, -0.20, 0.08);
  c.sensor_p[2] = knee_p + c.r[2] * Vec3d(0.0, -0.15, 0.05);
  c.sensor_p[3] = ankle_p + c.r[3] * Vec3d(0.07, -0.03, 0.0);
  return c;
}

/// Nominal sensor axes in segment coordinates (columns: sensor x, y, z).
Mat3d gait_nominal_mount(int i) {
  const Vec3d X = Vec3d::UnitX(), Y = Vec3d::UnitY(), Z = Vec3d::UnitZ();
  switch (i) {
    case 0: return from_columns(Y, Z, X);    // front of the pelvis (belt): z forward, x up
    case 3: return from_columns(X, -Z, Y);   // top of the foot: z up, x forward
    default: return from_columns(-Y, X, Z);  // lateral thigh / shank: z lateral, x distal
  }
}

/// The body config text with the calibration flexions' window on the joint whose child is
/// `child` (the functional step, pipeline.hpp); unchanged without flexions.
std::string with_flexion_window(const std::string& json, const std::string& child, const Timing& tm) {
  std::string out = json;
  if (tm.flexions == 0) return out;
  const std::string key = "\"child\": \"" + child + "\"}";
  char win[200];
  std::snprintf(win, sizeof win, "\"child\": \"%s\",\n     \"flexion_window\": {\"start_s\": %.1f, \"end_s\": %.1f}}",
                child.c_str(), kHold, kHold + tm.flex_s());
  out.replace(out.find(key), key.size(), win);
  return out;
}

struct Mount {
  Mat3d fixed;           // segment → sensor rotation at rest (nominal · misalignment)
  Vec3d wobble_amp, wobble_hz, wobble_phase;
  bool skin_slide = false;
  bool noise = true;

  Mat3d sensor_rotation(const ChainState& c, int i, double t) const {
    Vec3d rv = Vec3d::Zero();
    if (noise) {
      // Soft tissue moves with the movement: a fifth of the wobble when still.
      const double activity = 0.2 + 0.8 * c.activity;
      for (int k = 0; k < 3; ++k) rv[k] = activity * wobble_amp[k] * std::sin(2.0 * kPi * wobble_hz[k] * t + wobble_phase[k]);
      if (skin_slide) rv += 0.01 * c.slide_rad * (fixed.transpose() * Vec3d::UnitY());
    }
    const Quatd w = marg_scenario::quat_exp_rotvec(rv);
    return c.r[i] * fixed * marg::rotation_matrix(w);
  }
};

bool fail(std::string& error, const std::string& msg) {
  error = msg;
  return false;
}

}  // namespace

double limb_duration(double motion_s) {
  LimbScenarioOptions o;
  o.motion_s = motion_s;
  return limb_duration(o);
}
double limb_duration(const LimbScenarioOptions& o) { return timing_of(o).duration(); }

LimbPose limb_truth_pose(double t, double motion_s) {
  LimbScenarioOptions o;
  o.motion_s = motion_s;
  return limb_truth_pose(t, o);
}
LimbPose limb_truth_pose(double t, const LimbScenarioOptions& o) {
  const ChainState c = chain(t, timing_of(o));
  LimbPose p;
  for (int i = 0; i < 4; ++i) p.seg[i] = marg::quat_from_matrix(c.r[i]);
  return p;
}

namespace {

/// What differs between the chain scenarios; write_chain does the rest (mounting, clocks,
/// sensor errors, files).
struct ChainModel {
  std::function<ChainState(double)> chain;
  Mat3d (*nominal_mount)(int) = nullptr;
  int slide_segment = -1;
  double duration_s = 0.0;
};

bool write_chain(const ChainModel& model, const BodyConfig& cfg, const marg_scenario::MagneticEnvironment& env,
                 const LimbScenarioOptions& o, const std::string& dir, std::string& error) {
  const double duration = model.duration_s;
  const auto chain_at = model.chain;
  const Vec3d up(0.0, 0.0, 1.0);
  const double g = 9.80665;

  std::ofstream clock_file(dir + "/truth_clock.csv");
  clock_file << "node,offset_s,drift_ppm,start_s\n";
  std::ofstream mount_file(dir + "/truth_mount.csv");
  mount_file << "node,w,x,y,z\n";
  for (int i = 0; i < kNodes; ++i) {
    const int id = cfg.segments[static_cast<std::size_t>(i)].node;
    const std::uint64_t node_seed = marg_scenario::derive_seed(o.seed, 1000 + static_cast<std::uint64_t>(id));
    marg_scenario::Rng rng(marg_scenario::derive_seed(node_seed, 7));
    // The node's clock. Node 2 is put 6 s before its 32-bit µs wrap, so every run has one.
    double offset = rng.uniform(0.0, 4000.0);
    if (id == 2) offset = 4294.967296 - 6.0;
    double ppm = rng.uniform(-100.0, 100.0);
    const double start = rng.uniform(0.0, 0.3);
    if (!o.clock_errors) {
      offset = 0.0;
      ppm = 0.0;
    }
    const double rate = 1.0 + ppm * 1e-6;
    char line[128];
    std::snprintf(line, sizeof line, "%d,%.6f,%.3f,%.6f\n", id, offset, ppm, start);
    clock_file << line;

    Mount m;
    const Vec3d axis(rng.normal(), rng.normal(), rng.normal());
    const double tilt = rng.uniform(5.0, 15.0) * kDeg;
    if (i == 0) {
      // The base sensor: tilted freely, but its heading axis (z) placed facing the way the
      // subject faces within ±2° plus the option's deliberate error (see the header).
      const Vec3d tilt_axis(axis[0], 0.0, axis[2]);  // segment X–Z plane: leaves z's heading alone
      m.fixed = axis_rotation(1, (rng.uniform(-2.0, 2.0) + o.base_heading_error_deg) * kDeg) *
                marg::rotation_matrix(marg::quat_from_axis_angle<double>(tilt_axis, tilt)) * model.nominal_mount(i);
    } else {
      m.fixed = model.nominal_mount(i) * marg::rotation_matrix(marg::quat_from_axis_angle<double>(axis, tilt));
    }
    for (int k = 0; k < 3; ++k) {
      m.wobble_amp[k] = 0.5 * kDeg;
      m.wobble_hz[k] = rng.uniform(0.5, 2.0);
      m.wobble_phase[k] = rng.uniform(0.0, 2.0 * kPi);
    }
    {
      const Quatd q = marg::quat_from_matrix(m.fixed);
      std::snprintf(line, sizeof line, "%d,%.9f,%.9f,%.9f,%.9f\n", id, q[0], q[1], q[2], q[3]);
      mount_file << line;
    }
    m.skin_slide = i == model.slide_segment;
    m.noise = o.mount_noise;

    const marg_scenario::SensorSuite suite = marg_scenario::make_sensor_suite(
        o.sensor_errors ? marg_scenario::ErrorPreset::Calibrated : marg_scenario::ErrorPreset::Off, o.rate_hz,
        o.mag_rate_hz, node_seed);
    marg_scenario::SensorChannel gyro(suite.gyro, marg_scenario::derive_seed(node_seed, marg_scenario::stream::kGyro));
    marg_scenario::SensorChannel acc(suite.acc, marg_scenario::derive_seed(node_seed, marg_scenario::stream::kAcc));
    marg_scenario::SensorChannel mag(suite.mag, marg_scenario::derive_seed(node_seed, marg_scenario::stream::kMag));
    marg_scenario::Rng link(marg_scenario::derive_seed(node_seed, 8));

    const std::string base = dir + "/node" + std::to_string(id);
    marg_host::RecordingWriter w;
    if (!w.open(base + ".csv", /*with_truth=*/true, /*with_mag_new=*/true)) return fail(error, "cannot write " + base + ".csv");
    std::FILE* sync = std::fopen((base + ".sync.csv").c_str(), "w");
    if (sync == nullptr) return fail(error, "cannot write " + base + ".sync.csv");
    std::fprintf(sync, "node_us,host_s\n");

    const std::int64_t dt_us = std::llround(1e6 / o.rate_hz);
    const std::int64_t mag_dt_us = std::llround(1e6 / o.mag_rate_hz);
    const auto true_time = [&](std::int64_t node_us) { return (static_cast<double>(node_us) * 1e-6 - offset) / rate; };
    const auto sensor_at = [&](double t) { return m.sensor_rotation(chain_at(t), i, t); };
    const std::int64_t first_us = static_cast<std::int64_t>(std::ceil((offset + rate * start) * 1e6));
    std::int64_t next_mag_us = (first_us / mag_dt_us) * mag_dt_us;
    Vec3d mag_held = Vec3d::Zero();
    Mat3d prev_r = sensor_at(true_time(first_us - dt_us));
    double prev_t = true_time(first_us - dt_us);
    for (std::int64_t k = 0;; ++k) {
      const std::int64_t node_us = first_us + k * dt_us;
      const double t = true_time(node_us);
      if (t > duration) break;
      const ChainState c = chain_at(t);
      const Mat3d r = m.sensor_rotation(c, i, t);
      const Quatd q = marg::quat_from_matrix(r);
      const Vec3d gyr_true = marg_scenario::quat_log_rotvec(marg::quat_from_matrix(Mat3d(prev_r.transpose() * r))) / (t - prev_t);
      // Linear acceleration of the sensor: central difference of the closed-form position.
      const double h = 1e-3;
      const Vec3d a_lin = (chain_at(t + h).sensor_p[i] - 2.0 * c.sensor_p[i] + chain_at(t - h).sensor_p[i]) / (h * h);
      const Vec3d acc_true = r.transpose() * (g * up + a_lin);
      bool fresh = false;
      while (next_mag_us <= node_us) {
        const double t_mag = true_time(next_mag_us);
        const Mat3d rm = next_mag_us == node_us ? r : sensor_at(t_mag);
        const Vec3d pm = next_mag_us == node_us ? c.sensor_p[i] : chain_at(t_mag).sensor_p[i];
        mag_held = mag.measure(Vec3d(rm.transpose() * env.field_uT(t_mag, pm)));
        fresh = true;
        next_mag_us += mag_dt_us;
      }
      marg_host::RecordingRow row;
      row.t_s = static_cast<double>(node_us) * 1e-6;
      row.gyr = gyro.measure(gyr_true);
      row.acc = acc.measure(acc_true);
      row.mag = mag_held;
      row.truth = q;
      row.movement = true;
      row.mag_new = fresh ? 1 : 0;
      if (!w.write(row)) {
        std::fclose(sync);
        return fail(error, "write error on " + base + ".csv");
      }
      if (k % 10 == 0) {
        double latency = 0.001 - 0.002 * std::log(1.0 - link.uniform());
        if (link.uniform() < 0.02) latency += link.uniform(0.02, 0.2);
        if (!o.clock_errors) latency = 0.0;
        std::fprintf(sync, "%u,%.6f\n", static_cast<unsigned>(static_cast<std::uint64_t>(node_us) & 0xffffffffu), t + latency);
      }
      prev_r = r;
      prev_t = t;
    }
    if (!w.close()) {
      std::fclose(sync);
      return fail(error, "write error on " + base + ".csv");
    }
    if (std::fclose(sync) != 0) return fail(error, "write error on " + base + ".sync.csv");
  }

  std::FILE* tj = std::fopen((dir + "/truth_joints.csv").c_str(), "w");
  if (tj == nullptr) return fail(error, "cannot write " + dir + "/truth_joints.csv");
  std::fprintf(tj, "t");
  for (const std::string& col : cfg.joint_columns()) std::fprintf(tj, ",%s", col.c_str());
  std::fprintf(tj, "\n");
  const long n = static_cast<long>(std::floor(duration * 100.0 + 1e-9));
  for (long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * 0.01;
    const ChainState c = chain_at(t);
    std::fprintf(tj, "%.6f", t);
    for (const JointConfig& j : cfg.joints) {
      const std::vector<double> a = joint_angles(j.type, j.side, Mat3d(c.r[j.parent].transpose() * c.r[j.child]));
      for (std::size_t idx : j.angles) std::fprintf(tj, ",%.6f", a[idx] / kDeg);
    }
    std::fprintf(tj, "\n");
  }
  if (std::fclose(tj) != 0) return fail(error, "write error on truth_joints.csv");
  mount_file.close();
  clock_file.close();
  if (!mount_file || !clock_file) return fail(error, "write error on truth_mount.csv or truth_clock.csv");
  return true;
}

}  // namespace

bool write_upper_limb_reach(const LimbScenarioOptions& o, const std::string& dir, std::string& error) {
  if (!(o.motion_s > 0.0) || !(o.rate_hz > 0.0) || !(o.mag_rate_hz > 0.0))
    return fail(error, "motion duration and rates must be > 0");
  if (o.calib_flexions < 0 || o.calib_flexions > 20) return fail(error, "calibration flexions must be 0 … 20");
  const Timing tm = timing_of(o);
  // With calibration flexions the elbow gets their window (the functional step, pipeline.hpp).
  const std::string body_json = with_flexion_window(kBodyJson, "forearm_r", tm);
  BodyConfig cfg;
  if (!parse_body_config(body_json, "body.json", cfg, error)) return false;
  {
    std::ofstream f(dir + "/body.json");
    if (!(f << body_json)) return fail(error, "cannot write " + dir + "/body.json");
  }
  const double duration = tm.duration();
  // The earth's field alone (homogeneous), or with a magnet near the forearm (the options'
  // forearm_dipole_m): it comes in as the movement starts, from the forearm sensor's position
  // then towards the subject's right, and stays, swaying; every sensor sees it where it is.
  marg_scenario::MagneticEnvironment env;
  if (o.forearm_dipole_m > 0.0) {
    marg_scenario::DipoleEpisode d;
    d.t_on_s = tm.move_start();
    d.t_off_s = duration + 1.0;
    d.dist_m = o.forearm_dipole_m;
    d.moment_Am2 = o.forearm_dipole_Am2;
    d.dir = Vec3d(body_frame() * Vec3d::UnitZ());
    d.ref = chain(tm.move_start(), tm).sensor_p[2];
    env.magnets.push_back(d);
  }
  ChainModel m;
  m.chain = [tm](double t) { return chain(t, tm); };
  m.nominal_mount = limb_nominal_mount;
  m.slide_segment = 2;  // the forearm: its skin turns about the long axis with the elbow
  m.duration_s = duration;
  return write_chain(m, cfg, env, o, dir, error);
}

bool write_gait_knee(const LimbScenarioOptions& o, const std::string& dir, std::string& error) {
  if (!(o.motion_s > 0.0) || !(o.rate_hz > 0.0) || !(o.mag_rate_hz > 0.0))
    return fail(error, "motion duration and rates must be > 0");
  if (o.calib_flexions < 0 || o.calib_flexions > 20) return fail(error, "calibration flexions must be 0 … 20");
  if (o.pose_axial_deg != 0.0 || o.forearm_dipole_m > 0.0)
    return fail(error, "gait-knee has no pose error or forearm magnet");
  const Timing tm = timing_of(o);
  const std::string body_json = with_flexion_window(kGaitJson, "shank_r", tm);
  BodyConfig cfg;
  if (!parse_body_config(body_json, "body.json", cfg, error)) return false;
  {
    std::ofstream f(dir + "/body.json");
    if (!(f << body_json)) return fail(error, "cannot write " + dir + "/body.json");
  }
  ChainModel m;
  m.chain = [tm](double t) { return gait_chain(t, tm); };
  m.nominal_mount = gait_nominal_mount;
  m.slide_segment = 1;  // the thigh: its soft tissue turns about the femur with the knee
  m.duration_s = tm.duration();
  return write_chain(m, cfg, marg_scenario::MagneticEnvironment{}, o, dir, error);
}

}  // namespace marg_body
