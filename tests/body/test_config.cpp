// Body config: a full upper-limb file, and each refusal with its file:line.
#include <gtest/gtest.h>

#include "marg_body/config.hpp"

using namespace marg_body;

namespace {
const char* kGood = R"({
  "name": "right arm",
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
  "heading": {"segment": "thorax", "axis": "+x"},
  "calibration": {"start_s": 0.5, "still_s": 2}
}
)";

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const std::size_t p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  return p == std::string::npos ? s : s.replace(p, from.size(), to);
}

std::string error_of(const std::string& text) {
  BodyConfig c;
  std::string err;
  EXPECT_FALSE(parse_body_config(text, "body.json", c, err));
  return err;
}
}  // namespace

TEST(BodyConfig, ParsesAnUpperLimb) {
  BodyConfig c;
  std::string err;
  ASSERT_TRUE(parse_body_config(kGood, "body.json", c, err)) << err;
  EXPECT_EQ(c.name, "right arm");
  ASSERT_EQ(c.segments.size(), 4u);
  EXPECT_EQ(c.segments[2].node, 3);
  EXPECT_EQ(c.segments[2].opensim_body, "radius_r");
  EXPECT_EQ(c.segment_of_node(4), 3);
  EXPECT_EQ(c.segment_of_node(99), -1);
  ASSERT_EQ(c.joints.size(), 3u);
  EXPECT_EQ(c.joints[1].parent, 1u);
  EXPECT_EQ(c.joints[1].child, 2u);
  EXPECT_EQ(c.joints[1].side, Side::Right);
  EXPECT_EQ(c.calibration_start_s, 0.5);
  const std::vector<std::string> cols = c.joint_columns();
  const std::vector<std::string> want{"shoulder_r_plane", "shoulder_r_elevation", "shoulder_r_rotation",
                                      "shoulder_r_abduction", "shoulder_r_flexion", "shoulder_r_rotation_xzy",
                                      "elbow_r_flexion", "elbow_r_pronation", "wrist_r_flexion",
                                      "wrist_r_ulnar_deviation"};
  EXPECT_EQ(cols, want);
}

TEST(BodyConfig, MissingSegmentNamesTheLine) {
  EXPECT_EQ(error_of(replace(kGood, "\"child\": \"forearm_r\"", "\"child\": \"forarm_r\"")),
            "body.json:11: joint \"elbow_r\": no segment \"forarm_r\"");
}

TEST(BodyConfig, SyntaxErrorNamesTheLine) {
  const std::string e = error_of(replace(kGood, "\"side\": \"right\", \"opensim_body\": \"radius_r\"},",
                                         "\"side\": \"right\" \"opensim_body\": \"radius_r\"},"));
  EXPECT_EQ(e.substr(0, 13), "body.json:6: ") << e;
  EXPECT_NE(e.find("not valid JSON"), std::string::npos) << e;
}

TEST(BodyConfig, NodeErrorsNameTheLine) {
  EXPECT_EQ(error_of(replace(kGood, "\"node\": 3", "\"node\": 2")),
            "body.json:6: node 2 is on both \"upper_arm_r\" and \"forearm_r\"");
  EXPECT_EQ(error_of(replace(kGood, "\"node\": 3", "\"node\": 300")),
            "body.json:6: segment \"forearm_r\": \"node\" must be an integer 0..255");
  EXPECT_EQ(error_of(replace(kGood, "\"node\": 3,", "")),
            "body.json:6: segment \"forearm_r\": missing \"node\"");
}

TEST(BodyConfig, OtherRefusals) {
  EXPECT_EQ(error_of(replace(kGood, "\"kind\": \"2dof\"", "\"kind\": \"3dof\"")),
            "body.json:11: \"kind\" must be hinge, 2dof or ball");
  EXPECT_EQ(error_of(replace(kGood, "\"type\": \"wrist\"", "\"type\": \"finger\"")),
            "body.json:12: unknown joint type \"finger\" (shoulder, elbow, wrist, hip, knee, ankle)");
  EXPECT_EQ(error_of(replace(kGood, "\"type\": \"shoulder\", \"kind\": \"ball\"", "\"type\": \"shoulder\", \"kind\": \"hinge\"")),
            "body.json:10: a shoulder is a ball joint");
  EXPECT_EQ(error_of(replace(kGood, "\"axis\": \"+x\"", "\"axis\": \"x\"")),
            "body.json:14: heading axis must be one of +x -x +y -y +z -z");
  EXPECT_EQ(error_of(replace(kGood, "\"name\": \"right arm\",", "\"nmae\": \"right arm\",")),
            "body.json:2: unknown key \"nmae\" (known: name, segments, joints, heading, calibration)");
  EXPECT_EQ(error_of("[]"), "body.json:1: the top level must be an object");
  // A misspelt optional key in any object is refused, not defaulted (review finding).
  EXPECT_EQ(error_of(replace(kGood, "\"side\": \"right\", \"opensim_body\": \"humerus_r\"",
                             "\"sde\": \"right\", \"opensim_body\": \"humerus_r\"")),
            "body.json:5: unknown key \"sde\" (known: name, node, side, opensim_body)");
  EXPECT_EQ(error_of(replace(kGood, "\"kind\": \"2dof\"", "\"kidn\": \"2dof\"")),
            "body.json:11: unknown key \"kidn\" (known: name, type, kind, parent, child, flexion_window)");
  EXPECT_EQ(error_of(replace(kGood, "\"still_s\": 2", "\"stil_s\": 2")),
            "body.json:15: unknown key \"stil_s\" (known: start_s, still_s)");
  EXPECT_EQ(error_of(replace(kGood, "\"axis\": \"+x\"", "\"axis\": \"+x\", \"axes\": 1")),
            "body.json:14: unknown key \"axes\" (known: segment, axis)");
  // A repeated key would replace the first value silently: refused at the repeat.
  EXPECT_EQ(error_of(replace(kGood, "\"name\": \"right arm\",", "\"name\": \"right arm\", \"name\": \"left\",")),
            "body.json:2: key \"name\" appears twice in one object");
  BodyConfig c;
  std::string err;
  EXPECT_FALSE(load_body_config("/nonexistent/body.json", c, err));
  EXPECT_EQ(err, "/nonexistent/body.json: cannot open");
}

TEST(BodyConfig, FlexionWindowForTheFunctionalCalibration) {
  const std::string with = replace(kGood, "\"child\": \"forearm_r\"}",
                                   "\"child\": \"forearm_r\",\n     \"flexion_window\": {\"start_s\": 3, \"end_s\": 9.5}}");
  BodyConfig c;
  std::string err;
  ASSERT_TRUE(parse_body_config(with, "body.json", c, err)) << err;
  EXPECT_TRUE(c.joints[1].functional());
  EXPECT_FALSE(c.joints[0].functional());
  EXPECT_EQ(c.joints[1].flexion_start_s, 3.0);
  EXPECT_EQ(c.joints[1].flexion_end_s, 9.5);
  EXPECT_EQ(c.calibration_end_s(), 9.5);  // the pose ends at 2.5 s, the flexions later
  ASSERT_TRUE(parse_body_config(kGood, "body.json", c, err)) << err;
  EXPECT_EQ(c.calibration_end_s(), 2.5);
  EXPECT_EQ(error_of(replace(with, "\"end_s\": 9.5", "\"end_s\": 2")),
            "body.json:12: \"end_s\" must be after \"start_s\"");
  EXPECT_EQ(error_of(replace(with, "\"start_s\": 3, ", "")), "body.json:12: \"start_s\" must be a number >= 0");
  EXPECT_EQ(error_of(replace(with, "\"end_s\": 9.5", "\"end_s\": 9.5, \"ends\": 1")),
            "body.json:12: unknown key \"ends\" (known: start_s, end_s)");
  // Only an elbow or a knee (not a ball) has the one flexion axis the step finds.
  const std::string on_wrist = replace(kGood, "\"child\": \"hand_r\"}",
                                       "\"child\": \"hand_r\", \"flexion_window\": {\"start_s\": 3, \"end_s\": 9}}");
  EXPECT_EQ(error_of(on_wrist),
            "body.json:12: joint \"wrist_r\": a flexion window needs an elbow or knee of kind hinge or 2dof");
  EXPECT_EQ(error_of(replace(with, "\"kind\": \"2dof\"", "\"kind\": \"ball\"")),
            "body.json:12: joint \"elbow_r\": a flexion window needs an elbow or knee of kind hinge or 2dof");
  // One axis per segment: a second window on a joint sharing a segment is refused.
  const std::string twice = replace(replace(with, "\"type\": \"wrist\"", "\"type\": \"elbow\""), "\"child\": \"hand_r\"}",
                                    "\"child\": \"hand_r\", \"flexion_window\": {\"start_s\": 3, \"end_s\": 9}}");
  EXPECT_EQ(error_of(twice), "body.json:13: joint \"wrist_r\": segment \"forearm_r\" already takes its axis from the "
                             "flexion window of \"elbow_r\"");
}
