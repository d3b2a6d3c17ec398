// The `upper-limb-reach` scenario: a kinematic chain thorax → upper arm → forearm → hand
// (right side) doing reaching and drinking-like movements, with the exact truth.
//
//   0 … 4 s     the reference pose, still (the calibration window is 1 … 3 s)
//   with calib_flexions N > 0: 4 … 4+2.5N s the calibration flexions (the elbow 0–100° and
//               back per 2.5 s, pronation held, the upper arm swinging a little), body.json's
//               elbow "flexion_window"; then 0.5 s still, and everything below starts later
//   4 … 4+D s   movement: elbow flexion 0–140°, pronation −10…120°, shoulder elevation up to
//               70° in a changing plane with axial rotation, wrist flexion and deviation,
//               a little thorax sway; every angle ramps in and out (minimum-jerk envelope)
//   then 2 s of ramp down and 2 s still.
// The magnetic field is the earth's alone, or (forearm_dipole_m) with a magnet near the
// forearm from the movement's start (docs/body.md measures the heading correction with it).
// One sensor per segment, each with
//   * an unknown mounting: a nominal placement (thorax: z forward on the sternum; upper arm
//     and forearm: z lateral; hand: z dorsal) turned by a random 5–15° misalignment about a
//     random axis. The thorax sensor is the heading reference (body.json "heading": its +z
//     faces where the subject faces, as OpenSim's base_heading_axis): its tilt is as random
//     (5–15°), but its z axis is placed within ±2° of the facing direction about the vertical,
//     plus base_heading_error_deg. A heading placement error δ turns every segment frame by δ
//     about its long axis, so it enters each joint (docs/body.md measures what it costs);
//     finding the heading from a movement instead is the functional calibration, not built;
//   * soft-tissue-like mounting noise: a 0.5°-per-axis wobble (0.5–2 Hz, random phases; a fifth
//     of it while the subject is still) and,
//     on the forearm, a turn about the long axis of 1 % of the elbow flexion (skin sliding);
//   * the datasheet sensor errors (marg_scenario's calibrated preset, its own seed);
//   * its own clock: offset 0–4000 s (so some clocks wrap their 32-bit µs count during the
//     capture), drift ±100 ppm, and its own start time (0–0.3 s).
// The host (receiver) clock is the true time. Files written to DIR:
//   node<id>.csv        the node's recording (docs/recording-format.md) on the node's clock,
//                       t unwrapped, truth = the sensor's orientation;
//   node<id>.sync.csv   `node_us,host_s` every 10th sample: the node's 32-bit µs stamp (it
//                       wraps) against the time the host received it (1 ms fixed latency +
//                       exponential jitter of mean 2 ms + 2 % outliers of 20–200 ms);
//   truth_joints.csv    the joint angles (degrees) at 100 Hz on the host clock, same columns
//                       as marg-body's joints.csv;
//   truth_clock.csv     node,offset_s,drift_ppm: the true clock of each node;
//   truth_mount.csv     node,w,x,y,z: each sensor → segment rotation at rest (the mounting
//                       misalignment, without the wobble);
//   body.json           the body config a user would write.
#pragma once

#include <cstdint>
#include <string>

#include "marg_body/isb.hpp"

namespace marg_body {

struct LimbScenarioOptions {
  std::uint64_t seed = 1;
  double motion_s = 40.0;  ///< D above
  double rate_hz = 200.0;  ///< gyro/accelerometer ODR on each node's clock
  double mag_rate_hz = 80.0;
  bool sensor_errors = true;  ///< false: ideal sensors (the chain and clocks unchanged)
  bool clock_errors = true;   ///< false: every clock is the host's
  bool mount_noise = true;    ///< false: rigid mounting (misalignment kept)
  double base_heading_error_deg = 0.0;  ///< added to the thorax sensor's heading placement
  /// > 0: a magnet (marg_scenario::DipoleEpisode) comes to this distance (m) from where the
  /// forearm sensor is when the movement starts, towards the subject's right, and stays
  /// (swaying ±5 cm): the field at the forearm then changes as it moves. 0: homogeneous field.
  double forearm_dipole_m = 0.0;
  double forearm_dipole_Am2 = 0.5;  ///< its moment
  /// Elbow flexions for the functional calibration after the pose (see above); 0: none.
  int calib_flexions = 0;
  /// The pose held imperfectly: the upper arm turned by this about its long axis (the shoulder's
  /// axial rotation) in the pose and the flexions, fading out as the movement starts. The pose
  /// calibration takes it for zero; the functional step finds the elbow's axis regardless.
  double pose_axial_deg = 0.0;
};

/// The four segment orientations (segment → NWU) at true time t, in the order thorax,
/// upper arm, forearm, hand.
struct LimbPose {
  Quatd seg[4];
};
[[nodiscard]] LimbPose limb_truth_pose(double t, double motion_s);
[[nodiscard]] LimbPose limb_truth_pose(double t, const LimbScenarioOptions& o);
/// Total length of the scenario (s).
[[nodiscard]] double limb_duration(double motion_s);
[[nodiscard]] double limb_duration(const LimbScenarioOptions& o);

/// Writes the files listed above into dir (which must exist); false with a message.
[[nodiscard]] bool write_upper_limb_reach(const LimbScenarioOptions& o, const std::string& dir,
                                          std::string& error);

/// The `gait-knee` scenario: pelvis → thigh → shank → foot (right leg) walking on a treadmill
/// (the pelvis stays in place, bobbing), with the same phases, mounting, sensor errors, clocks
/// and files as above (the pose error and the magnet are refused; calibration flexions are
/// the knee's, 0–100° per 2.5 s while the thigh swings, with body.json's knee window):
/// 0 … 4 s the standing pose (calibration 1 … 3 s), then D s of gait at 1.1 s per stride,
/// ramped in and out over 2 s: hip flexion +30…−10° with ±5° adduction and rotation (ball),
/// knee flexion (Grood & Suntay) ~15° at loading and ~63° in swing with ±5° rotation and no
/// varus (2dof), ankle dorsiflexion up to 8° and plantarflexion up to ~13° with ±4° inversion
/// (2dof), pelvis tilt,
/// obliquity and rotation of a few degrees. Sensors: front of the pelvis (z forward, the
/// heading axis), lateral thigh and shank (z lateral), top of the foot (z up); the thigh's
/// soft tissue turns by 1 % of the knee flexion about the femur.
[[nodiscard]] bool write_gait_knee(const LimbScenarioOptions& o, const std::string& dir, std::string& error);

}  // namespace marg_body
