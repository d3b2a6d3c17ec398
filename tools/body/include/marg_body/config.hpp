// The body model a capture uses (docs/body.md has the schema and an example): which node id
// sits on which segment, the joints between segments and their kind, and which sensor axis
// of the base segment points forward in the calibration pose. JSON, read with nlohmann-json;
// every error names the file and the line of the offending value.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "marg_body/isb.hpp"

namespace marg_body {

enum class SegmentSide { None, Right, Left };
enum class JointKind { Hinge, TwoDof, Ball };

struct SegmentConfig {
  std::string name;          ///< e.g. "upper_arm_r"
  int node = -1;             ///< node id of the sensor on it (0..255)
  SegmentSide side = SegmentSide::None;
  std::string opensim_body;  ///< OpenSim body name; the .sto column is <opensim_body>_imu
};

struct JointConfig {
  std::string name;  ///< column prefix, e.g. "elbow_r"
  JointType type = JointType::Elbow;
  JointKind kind = JointKind::Ball;
  std::size_t parent = 0;  ///< index into BodyConfig::segments
  std::size_t child = 0;
  Side side = Side::Right;  ///< from the child segment (a segment without side: right)
  /// Indices into angle_names(type) of the angles this kind leaves free: hinge the first,
  /// two degrees of freedom the type's pair (elbow: flexion + pronation; wrist, ankle: the
  /// first two; knee: flexion + rotation), ball all of them.
  std::vector<std::size_t> angles;
  /// Functional calibration (pipeline.hpp): the window in which the subject flexes this
  /// hinge-like joint (elbow or knee only), in the same seconds as the pose window; NaN: none.
  double flexion_start_s = std::numeric_limits<double>::quiet_NaN();
  double flexion_end_s = std::numeric_limits<double>::quiet_NaN();
  [[nodiscard]] bool functional() const { return flexion_end_s > flexion_start_s; }
};

struct BodyConfig {
  std::string name;
  std::vector<SegmentConfig> segments;
  std::vector<JointConfig> joints;
  std::size_t heading_segment = 0;  ///< base segment for the heading (IMU Placer's base IMU)
  Vec3d heading_axis = Vec3d::UnitX();  ///< sensor axis pointing forward in the pose
  double still_s = 2.0;              ///< calibration pose: how long it is held
  double calibration_start_s = 0.0;  ///< where the pose starts (s after the common start)

  /// Where every calibration window (the pose and each joint's flexion window) has ended.
  [[nodiscard]] double calibration_end_s() const;
  /// The index of the segment carrying node `id`, or -1.
  [[nodiscard]] int segment_of_node(int id) const;
  /// The output column names of every joint: <joint>_<angle>.
  [[nodiscard]] std::vector<std::string> joint_columns() const;
};

[[nodiscard]] const char* to_string(JointKind k);

/// Parses JSON text; `file` names it in errors ("file:line: message").
[[nodiscard]] bool parse_body_config(const std::string& text, const std::string& file,
                                     BodyConfig& out, std::string& error);
[[nodiscard]] bool load_body_config(const std::string& path, BodyConfig& out, std::string& error);

}  // namespace marg_body
