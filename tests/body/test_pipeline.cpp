// Slerp resampling, the upper-limb-reach scenario, and marg-body's pipeline
// end to end against the scenario's truth, with the bad inputs: an unknown node id, a missing
// segment, a node dropping out mid-capture, a node that never sends, a pose that was not still;
// and the live form (marg-recv --body) against the offline one on the same samples.
#include <gtest/gtest.h>

#include "../common/test_units.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>

#include "marg_body/align.hpp"
#include "marg_body/limb_scenario.hpp"
#include "marg_body/live.hpp"
#include "marg_body/pipeline.hpp"
#include "marg_body/plots.hpp"
#include "marg_eval/joints.hpp"
#include "marg_eval/plot.hpp"
#include "marg_host/recording.hpp"

using namespace marg_body;

namespace {

using marg_tests::kDeg;

std::string dir_of(const std::string& name) {
  const std::string d = std::string(MARG_BODY_TEST_OUT) + "/" + name;
  std::filesystem::create_directories(d);
  return d;
}

/// A segment's Z (the elbow's or knee's flexion axis) in its sensor's frame, from a scenario's
/// truth_mount.csv (the sensor → segment rotation).
Vec3d true_hinge_axis(const std::string& dir, int node) {
  std::ifstream f(dir + "/truth_mount.csv");
  std::string line;
  std::getline(f, line);
  while (std::getline(f, line)) {
    int id = 0;
    double w = 0, x = 0, y = 0, z = 0;
    if (std::sscanf(line.c_str(), "%d,%lf,%lf,%lf,%lf", &id, &w, &x, &y, &z) == 5 && id == node)
      return marg::rotation_matrix(Quatd(w, x, y, z)).transpose() * Vec3d::UnitZ();
  }
  ADD_FAILURE() << "node " << node << " not in " << dir << "/truth_mount.csv";
  return Vec3d::Zero();
}

double axis_angle_deg(const Vec3d& a, const Vec3d& b) {
  return std::acos(std::min(1.0, std::fabs(a.normalized().dot(b.normalized())))) / kDeg;
}

}  // namespace

TEST(BodyAlign, SlerpResamplingMarksGaps) {
  const Quatd a = marg::quat_identity<double>();
  const Quatd b = marg::quat_from_axis_angle<double>(Vec3d(0, 0, 1), 0.4);
  const std::vector<double> t{0.0, 0.01, 0.02, 0.5, 0.51};
  const std::vector<Quatd> q{a, b, a, a, b};
  std::vector<Gap> gaps;
  const std::vector<Quatd> r = resample_slerp(t, q, {-0.01, 0.005, 0.015, 0.2, 0.505, 0.6}, 0.1, &gaps);
  EXPECT_TRUE(std::isnan(r[0][0]));  // before the data
  EXPECT_NEAR(marg::quat_angle(r[1], marg::quat_from_axis_angle<double>(Vec3d(0, 0, 1), 0.2)), 0.0, 1e-9);
  EXPECT_NEAR(marg::quat_angle(r[2], marg::quat_from_axis_angle<double>(Vec3d(0, 0, 1), 0.2)), 0.0, 1e-9);
  EXPECT_TRUE(std::isnan(r[3][0]));  // inside the 0.48 s gap: not interpolated
  EXPECT_NEAR(marg::quat_angle(r[4], marg::quat_from_axis_angle<double>(Vec3d(0, 0, 1), 0.2)), 0.0, 1e-9);
  EXPECT_TRUE(std::isnan(r[5][0]));  // after the data
  ASSERT_EQ(gaps.size(), 1u);
  EXPECT_DOUBLE_EQ(gaps[0].from_s, 0.02);
  EXPECT_DOUBLE_EQ(gaps[0].to_s, 0.5);
}

class BodyPipeline : public ::testing::Test {
 protected:
  static std::string dir;
  // The capture is written once per ctest run by the fixture test body_scenario_fixture
  // (marg-scenario with these settings); run alone, the binary writes it itself.
  static void SetUpTestSuite() {
    LimbScenarioOptions o;
    o.seed = 3;
    o.motion_s = MARG_BODY_TEST_MOTION_S;
    o.rate_hz = MARG_BODY_TEST_RATE_HZ;
    dir = capture_once("ulr", o);
  }
  /// The capture in MARG_BODY_TEST_OUT/name, written with o unless its fixture test already did.
  static std::string capture_once(const std::string& name, const LimbScenarioOptions& o) {
    const std::string d = dir_of(name);
    std::string err;
    if (!std::filesystem::exists(d + "/body.json")) {
      EXPECT_TRUE(write_upper_limb_reach(o, d, err)) << err;
    }
    return d;
  }
  static std::vector<std::string> files(const std::string& d) {
    return {d + "/node1.csv", d + "/node2.csv", d + "/node3.csv", d + "/node4.csv"};
  }
  // The capture's rows in receiver-time order, each at the time the offline clock fit gives it:
  // what LiveBody (marg-recv --body) is fed in these tests.
  struct LiveItem {
    double t_host;
    int node;
    marg_host::RecordingRow row;
  };
  static std::vector<LiveItem> live_items(const BodyConfig& cfg, const PipelineResult& r) {
    std::vector<LiveItem> items;
    for (std::size_t s = 0; s < 4; ++s) {
      marg_host::RecordingReader rd;
      EXPECT_TRUE(rd.open(files(dir)[s])) << rd.error().str();
      marg_host::RecordingRow row;
      while (rd.next(row)) items.push_back({r.nodes[s].fit.host_at(row.t_s), cfg.segments[s].node, row});
    }
    std::stable_sort(items.begin(), items.end(), [](const LiveItem& a, const LiveItem& b) { return a.t_host < b.t_host; });
    return items;
  }
  // marg-body's run on the capture (into r) and the capture's rows as LiveBody is fed them.
  static std::vector<LiveItem> offline_and_live_items(const BodyConfig& cfg, PipelineResult& r) {
    std::string err;
    EXPECT_TRUE(run_pipeline(cfg, files(dir), PipelineOptions{}, r, err)) << err;
    return r.nodes.empty() ? std::vector<LiveItem>{} : live_items(cfg, r);
  }
  // Every live row is marg-body's row at its grid instant (100 Hz): the same angles within
  // 1e-9°, empty in the same places, and at least 90 % of the cells with a value.
  static void expect_offline_rows(const std::vector<LiveRow>& rows, const PipelineResult& r) {
    ASSERT_FALSE(r.grid_s.empty());
    const long k0 = std::lround(r.grid_s.front() * 100.0);
    double worst = 0.0;
    std::size_t nan_mismatch = 0, finite = 0;
    for (const LiveRow& row : rows) {
      const long k = std::lround(row.t_s * 100.0) - k0;
      ASSERT_TRUE(k >= 0 && k < static_cast<long>(r.grid_s.size())) << row.t_s;
      ASSERT_NEAR(r.grid_s[static_cast<std::size_t>(k)], row.t_s, 1e-9);
      ASSERT_EQ(row.angles_deg.size(), r.columns.size());
      for (std::size_t c = 0; c < r.columns.size(); ++c) {
        const double a = row.angles_deg[c], b = r.angles_deg[static_cast<std::size_t>(k)][c];
        if (std::isnan(a) != std::isnan(b)) ++nan_mismatch;
        else if (!std::isnan(a)) {
          ++finite;
          worst = std::max(worst, std::fabs(a - b));
        }
      }
    }
    EXPECT_EQ(nan_mismatch, 0u);
    EXPECT_GT(finite, rows.size() * r.columns.size() * 9 / 10);
    EXPECT_LT(worst, 1e-9);
  }
  static BodyConfig config() {
    BodyConfig c;
    std::string err;
    EXPECT_TRUE(load_body_config(dir + "/body.json", c, err)) << err;
    return c;
  }
  // min_scored: the share of the grid each angle must actually be scored on (a pipeline that
  // blanked most of its output to nan would otherwise pass on the rows it kept).
  static std::map<std::string, double> score(const PipelineResult& r, double min_scored = 0.95) {
    marg_eval::JointTable est, truth;
    est.columns = r.columns;
    est.t = r.grid_s;
    est.v = r.angles_deg;
    std::string err;
    EXPECT_TRUE(marg_eval::read_joint_table(dir + "/truth_joints.csv", truth, err)) << err;
    std::vector<marg_eval::JointScore> s;
    std::vector<std::string> unmatched;
    EXPECT_TRUE(marg_eval::score_joints(est, truth, 0.0, s, unmatched, err)) << err;
    EXPECT_TRUE(unmatched.empty());
    std::map<std::string, double> m;
    for (const auto& x : s) {
      m[x.column] = x.rmse_deg;
      EXPECT_GE(static_cast<double>(x.rows), min_scored * static_cast<double>(est.t.size()))
          << x.column << ": " << x.rows << " of " << est.t.size() << " rows scored, " << x.skipped << " skipped";
    }
    return m;
  }
};
std::string BodyPipeline::dir;

// marg-scenario's --forearm-dipole: from the movement's start (4 s) the forearm's sensor
// (node 3) reads a field far from the earth's 48 µT, the thorax's (node 1, ~0.5 m away) much
// less; before it, every sensor reads the earth's field.
TEST(BodyScenario, ForearmDipoleDisturbsTheForearmFromTheMovementsStart) {
  LimbScenarioOptions o;
  o.seed = 5;
  o.motion_s = 1.0;
  o.rate_hz = 50.0;
  o.mag_rate_hz = 25.0;
  o.sensor_errors = false;
  o.clock_errors = false;
  o.forearm_dipole_m = 0.15;
  const std::string d = dir_of("ulr_dipole");
  std::string err;
  ASSERT_TRUE(write_upper_limb_reach(o, d, err)) << err;
  double before[2] = {0.0, 0.0}, after[2] = {0.0, 0.0};
  const int nodes[2] = {1, 3};
  for (int i = 0; i < 2; ++i) {
    marg_host::RecordingReader rd;
    ASSERT_TRUE(rd.open(d + "/node" + std::to_string(nodes[i]) + ".csv")) << rd.error().str();
    marg_host::RecordingRow row;
    while (rd.next(row)) {
      const double dev = std::abs(row.mag.norm() - 48.0);
      if (row.t_s < 3.9) before[i] = std::max(before[i], dev);
      if (row.t_s > 5.5) after[i] = std::max(after[i], dev);
    }
  }
  std::printf("|B| - 48 uT, largest: thorax %.2f before / %.2f after, forearm %.2f / %.2f\n", before[0], after[0],
              before[1], after[1]);
  EXPECT_LT(before[0], 0.01);
  EXPECT_LT(before[1], 0.01);
  EXPECT_GT(after[1], 5.0);
  EXPECT_LT(after[0], 0.5 * after[1]);
}

TEST_F(BodyPipeline, ScenarioFiles) {
  marg_eval::JointTable truth;
  std::string err;
  ASSERT_TRUE(marg_eval::read_joint_table(dir + "/truth_joints.csv", truth, err)) << err;
  double flex_max = -1e9, flex_min = 1e9, pron_min = 1e9, pron_max = -1e9, elev_max = 0.0;
  std::size_t cf = 0, cp = 0, ce = 0;
  for (std::size_t i = 0; i < truth.columns.size(); ++i) {
    if (truth.columns[i] == "elbow_r_flexion") cf = i;
    if (truth.columns[i] == "elbow_r_pronation") cp = i;
    if (truth.columns[i] == "shoulder_r_elevation") ce = i;
  }
  for (const auto& row : truth.v) {
    flex_max = std::max(flex_max, row[cf]);
    flex_min = std::min(flex_min, row[cf]);
    pron_min = std::min(pron_min, row[cp]);
    pron_max = std::max(pron_max, row[cp]);
    elev_max = std::max(elev_max, row[ce]);
  }
  EXPECT_NEAR(flex_min, 0.0, 1e-6);
  EXPECT_GT(flex_max, 139.9);
  EXPECT_LT(pron_min, -5.0);
  EXPECT_GT(pron_max, 110.0);
  EXPECT_GT(elev_max, 65.0);
  // Node 2's clock wraps its 32-bit count during the capture.
  std::ifstream s(dir + "/node2.sync.csv");
  std::string line;
  std::getline(s, line);
  unsigned long long prev = 0, wraps = 0;
  while (std::getline(s, line)) {
    const unsigned long long v = std::stoull(line.substr(0, line.find(',')));
    if (v < prev) ++wraps;
    prev = v;
  }
  EXPECT_EQ(wraps, 1u);
}

TEST_F(BodyPipeline, JointAnglesMeetTheTargetsAndCalibrationRefusesBadPoses) {
  PreparedCapture prep;
  PipelineResult r;
  std::string err;
  ASSERT_TRUE(prepare_capture(config(), files(dir), PipelineOptions{}, prep, err)) << err;
  ASSERT_TRUE(finish_pipeline(config(), prep, PipelineOptions{}, r, err)) << err;
  const auto m = score(r);
  std::printf("elbow flexion %.3f, pronation %.3f, shoulder elevation %.3f deg RMSE\n", m.at("elbow_r_flexion"),
              m.at("elbow_r_pronation"), m.at("shoulder_r_elevation"));
  EXPECT_LE(m.at("elbow_r_flexion"), 2.0);
  EXPECT_LE(m.at("elbow_r_pronation"), 3.0);
  EXPECT_LE(m.at("shoulder_r_elevation"), 3.0);
  // The clock fits map each node's clock (truth_clock.csv) to the host's within 0.5 ms over
  // the capture, beyond the link's fixed 1 ms latency.
  std::ifstream clocks(dir + "/truth_clock.csv");
  std::string line;
  std::getline(clocks, line);
  const double span = limb_duration(MARG_BODY_TEST_MOTION_S);
  for (std::size_t i = 0; i < 4 && std::getline(clocks, line); ++i) {
    std::stringstream ss(line);
    std::string id, off, ppm;
    std::getline(ss, id, ',');
    std::getline(ss, off, ',');
    std::getline(ss, ppm, ',');
    for (double t : {0.5, span - 0.5}) {
      const double node_s = std::stod(off) + (1.0 + std::stod(ppm) * 1e-6) * t;
      EXPECT_NEAR(r.nodes[i].fit.host_at(node_s), t + 0.001, 0.5e-3) << "node " << id << " at " << t << " s";
    }
  }
  // The pose refused: not still (in the middle of the movement), no data, vertical heading axis.

  BodyConfig c = config();
  c.calibration_start_s = 8.0;  // in the middle of the movement
  EXPECT_FALSE(finish_pipeline(c, prep, PipelineOptions{}, r, err));
  EXPECT_EQ(err.rfind("calibration: segment ", 0), 0u) << err;
  EXPECT_NE(err.find("not still in the pose window 8.00 … 10.00 s"), std::string::npos) << err;
  c = config();
  c.calibration_start_s = 100.0;  // after the end
  EXPECT_FALSE(finish_pipeline(c, prep, PipelineOptions{}, r, err));
  EXPECT_NE(err.find("only 0.00 s of data"), std::string::npos) << err;
  c = config();
  c.heading_axis = Vec3d(1, 0, 0);  // the thorax sensor's x points up in the pose
  EXPECT_FALSE(finish_pipeline(c, prep, PipelineOptions{}, r, err));
  EXPECT_NE(err.find("within 60° of vertical"), std::string::npos) << err;
  // Without the clock fit each node's own clock is taken as the host's: the nodes land
  // thousands of seconds apart and the pose window (1 … 3 s) holds no data, so the
  // calibration refuses.
  PipelineOptions trust;
  trust.clock = ClockMode::Trust;
  PipelineResult bad;
  EXPECT_FALSE(run_pipeline(config(), files(dir), trust, bad, err));
  EXPECT_NE(err.find("only 0.00 s of data in the pose window"), std::string::npos) << err;
}

// The heading correction in the pipeline: the forearm's filtered orientation turned by −20°
// about the vertical from 4.5 s on (as a magnet near it would, once the movement has begun).
// With the correction on, the δ found over the movement is the unperturbed run's plus 20°
// (the constraint does not care where the offset came from: within 0.05°), and elbow flexion
// stays within the target; with it off, the same capture misses it.
TEST_F(BodyPipeline, HeadingCorrectionRecoversAForearmHeadingOffset) {
  PreparedCapture prep;
  std::string err;
  const BodyConfig cfg = config();
  ASSERT_TRUE(prepare_capture(cfg, files(dir), PipelineOptions{}, prep, err)) << err;
  const std::size_t fa = 2;  // thorax, upper arm, forearm, hand
  ASSERT_EQ(cfg.segments[fa].name, "forearm_r");
  PreparedCapture bent = prep;
  const double step_s = 4.5, offset = -20.0 * kDeg;
  for (std::size_t k = 0; k < bent.series[fa].q.size(); ++k)
    if (bent.series[fa].t_host[k] >= step_s)
      bent.series[fa].q[k] = marg::quat_mul(heading_rotation(offset), bent.series[fa].q[k]);
  PipelineOptions on;
  on.heading_correction = true;
  PipelineResult base_on, bent_off, bent_on;
  ASSERT_TRUE(finish_pipeline(cfg, prep, on, base_on, err)) << err;
  ASSERT_TRUE(finish_pipeline(cfg, bent, PipelineOptions{}, bent_off, err)) << err;
  ASSERT_TRUE(finish_pipeline(cfg, bent, on, bent_on, err)) << err;
  EXPECT_TRUE(bent_off.heading.empty());
  ASSERT_EQ(bent_on.heading.size(), cfg.joints.size());
  // The recovered offset: bent_on's corrected forearm against base_on's, rows whose window
  // lies after the step and within the movement (which ends 4 s before the capture's end).
  const double t_end = bent_on.grid_s.back() - 4.0 - 0.5 * on.heading.window_s;
  std::size_t checked = 0;
  double worst = 0.0;
  for (std::size_t g = 0; g < bent_on.grid_s.size(); ++g) {
    const double t = bent_on.grid_s[g];
    if (t < step_s + 0.5 * on.heading.window_s + 0.5 || t > t_end) continue;
    const Quatd x = base_on.sensor_q[g][fa], y = bent_on.sensor_q[g][fa];
    if (!x.allFinite() || !y.allFinite()) continue;
    const Quatd d = marg::quat_mul(x, marg::quat_conj(y));  // earth-frame difference
    worst = std::max(worst, 2.0 * std::acos(std::min(1.0, std::fabs(d[0]))) / kDeg);
    ++checked;
  }
  EXPECT_GT(checked, static_cast<std::size_t>(0.5 * (t_end - step_s) * 100.0));
  std::printf("heading offset -20 deg: corrected forearm within %.4f deg of the unperturbed corrected run over %zu rows\n",
              worst, checked);
  EXPECT_LT(worst, 0.05);
  for (const HeadingReport& h : bent_on.heading) {
    if (h.joint != "elbow_r") continue;
    EXPECT_TRUE(h.applied);
    EXPECT_GT(h.weak, 0u);  // the still pose, forearm vertical: not observable, counted
    EXPECT_GT(h.max_abs_deg, 15.0);
  }
  const auto m_off = score(bent_off), m_on = score(bent_on);
  std::printf("elbow flexion RMSE with the -20 deg forearm heading: correction off %.3f, on %.3f deg\n",
              m_off.at("elbow_r_flexion"), m_on.at("elbow_r_flexion"));
  EXPECT_LE(m_on.at("elbow_r_flexion"), 3.0);
  EXPECT_GT(m_off.at("elbow_r_flexion"), 3.0);
}

TEST_F(BodyPipeline, UnknownNodeAndMissingSegment) {
  PipelineResult r;
  std::string err;
  std::vector<std::string> f = files(dir);
  f.push_back(dir + "/node9.csv");
  EXPECT_FALSE(run_pipeline(config(), f, PipelineOptions{}, r, err));
  EXPECT_EQ(err, dir + "/node9.csv: node 9 is not in the body config (its nodes: 1, 2, 3, 4)");
  f = files(dir);
  f.pop_back();
  EXPECT_FALSE(run_pipeline(config(), f, PipelineOptions{}, r, err));
  EXPECT_EQ(err, "segment hand_r (node 4): no recording given");
  EXPECT_FALSE(run_pipeline(config(), {dir + "/truth_joints.csv"}, PipelineOptions{}, r, err));
  EXPECT_NE(err.find("cannot tell the node id"), std::string::npos);
  EXPECT_EQ(node_id_from_path("/x/node12.csv.gz"), 12);
  EXPECT_EQ(node_id_from_path("/x/node.csv"), -1);
}

TEST_F(BodyPipeline, NodeDroppingOutAndNodeThatNeverSends) {
  const std::string d = dir_of("ulr_dropout");
  // Node 3 (forearm) loses 3 s of its recording, 10 s into the capture; node 4 (hand) sends
  // nothing (a header and no row).
  for (int id = 1; id <= 4; ++id) {
    std::ifstream in(dir + "/node" + std::to_string(id) + ".csv");
    std::ofstream out(d + "/node" + std::to_string(id) + ".csv");
    std::string line;
    double t0 = -1.0;
    int n = 0;
    while (std::getline(in, line)) {
      if (++n <= 2 || line.empty() || line[0] == '#') {
        out << line << "\n";
        continue;
      }
      const double t = std::stod(line.substr(0, line.find(',')));
      if (t0 < 0.0) t0 = t;
      if (id == 4) continue;
      if (id == 3 && t - t0 > 10.0 && t - t0 < 13.0) continue;
      out << line << "\n";
    }
    std::filesystem::copy_file(dir + "/node" + std::to_string(id) + ".sync.csv", d + "/node" + std::to_string(id) + ".sync.csv",
                               std::filesystem::copy_options::overwrite_existing);
  }
  PipelineResult r;
  std::string err;
  ASSERT_TRUE(run_pipeline(config(), files(d), PipelineOptions{}, r, err)) << err;
  EXPECT_FALSE(r.nodes[3].present);
  ASSERT_EQ(r.nodes[2].gaps.size(), 1u);
  EXPECT_NEAR(r.nodes[2].gaps[0].to_s - r.nodes[2].gaps[0].from_s, 3.0, 0.02);
  std::size_t c_elbow = 0, c_shoulder = 0, c_wrist = 0;
  for (std::size_t i = 0; i < r.columns.size(); ++i) {
    if (r.columns[i] == "elbow_r_flexion") c_elbow = i;
    if (r.columns[i] == "shoulder_r_elevation") c_shoulder = i;
    if (r.columns[i] == "wrist_r_flexion") c_wrist = i;
  }
  std::size_t in_gap = 0;
  for (std::size_t g = 0; g < r.grid_s.size(); ++g) {
    EXPECT_TRUE(std::isnan(r.angles_deg[g][c_wrist]));  // the hand never sent
    const double t = r.grid_s[g];
    if (t > r.nodes[2].gaps[0].from_s && t < r.nodes[2].gaps[0].to_s) {
      ++in_gap;
      EXPECT_TRUE(std::isnan(r.angles_deg[g][c_elbow])) << t;
      EXPECT_TRUE(std::isfinite(r.angles_deg[g][c_shoulder])) << t;  // the other joints go on
    }
  }
  EXPECT_GT(in_gap, 290u);
  const auto m = score(r, 0.0);  // the gap and the silent hand are checked row by row above
  EXPECT_LE(m.at("elbow_r_flexion"), 2.0);  // outside the gap, as good as before
  std::string werr;
  ASSERT_TRUE(write_outputs(config(), r, d, werr)) << werr;
}


TEST_F(BodyPipeline, RowsBeforeTheFilterInitialisesAreCounted) {
  // Node 1 (thorax) with no accelerometer (zeros) in its first 50 rows: the filter cannot
  // initialise on them, so they give no orientation, and the report counts them.
  const std::string d = dir_of("ulr_noinit");
  for (int id = 1; id <= 4; ++id) {
    const std::string f = "/node" + std::to_string(id);
    std::ifstream in(dir + f + ".csv");
    std::ofstream out(d + f + ".csv");
    std::string line;
    int rows = 0;
    while (std::getline(in, line)) {
      if (id == 1 && !line.empty() && line[0] != '#' && line[0] != 't' && rows++ < 50) {
        std::stringstream ss(line);
        std::string cell, edited;
        for (int c = 0; std::getline(ss, cell, ','); ++c) edited += (c ? "," : "") + (c >= 4 && c <= 6 ? "0" : cell);
        line = edited;
      }
      out << line << "\n";
    }
    std::filesystem::copy_file(dir + f + ".sync.csv", d + f + ".sync.csv", std::filesystem::copy_options::overwrite_existing);
  }
  PreparedCapture base, cut;
  std::string err;
  ASSERT_TRUE(prepare_capture(config(), files(dir), PipelineOptions{}, base, err)) << err;
  ASSERT_TRUE(prepare_capture(config(), files(d), PipelineOptions{}, cut, err)) << err;
  for (std::size_t s = 0; s < 4; ++s) {
    // Every row is accounted for: before initialisation, or an orientation.
    EXPECT_EQ(cut.nodes[s].samples, cut.nodes[s].before_init + cut.series[s].q.size()) << s;
    EXPECT_EQ(base.nodes[s].samples, base.nodes[s].before_init + base.series[s].q.size()) << s;
  }
  EXPECT_EQ(cut.nodes[0].before_init, base.nodes[0].before_init + 50);
  for (std::size_t s = 1; s < 4; ++s) EXPECT_EQ(cut.nodes[s].before_init, base.nodes[s].before_init) << s;
}

TEST_F(BodyPipeline, LiveRowsEqualTheOfflinePipelineOnTheSameSamples) {
  // LiveBody (marg-recv --body) fed the capture's rows in receiver-time order, each at the time
  // the offline clock fit gives it, polled every 10 ms as they come: the rows of marg-body's
  // grid with the same angles (the same filter on the same samples, the same calibration);
  // then a node that never sends and one dropping out, and a pose window after the end.
  const BodyConfig cfg = config();
  PipelineResult r;
  const std::vector<LiveItem> items = offline_and_live_items(cfg, r);
  ASSERT_FALSE(items.empty());
  std::string err;
  LiveBody live;
  ASSERT_TRUE(live.init(cfg, PipelineOptions{}, 0.2, err)) << err;
  std::vector<LiveRow> rows;
  double next_poll = items.front().t_host;
  std::size_t rows_before_pose_end = 0;
  for (const LiveItem& it : items) {
    if (it.t_host >= next_poll) {
      ASSERT_TRUE(live.poll(it.t_host, rows, err)) << err;
      if (it.t_host < cfg.calibration_start_s + cfg.still_s) rows_before_pose_end = rows.size();
      next_poll += 0.01;
    }
    live.add(it.node, it.row.t_s, it.t_host, it.row);
  }
  ASSERT_TRUE(live.finish(rows, err)) << err;
  EXPECT_EQ(rows_before_pose_end, 0u);  // nothing goes out before the calibration
  EXPECT_TRUE(live.calibrated());
  EXPECT_EQ(live.unknown_samples() + live.stale_samples() + live.stepped_back_samples() + live.late_samples(), 0u);
  EXPECT_DOUBLE_EQ(live.heading_deg(), r.heading_deg);
  ASSERT_EQ(rows.size(), r.grid_s.size());
  EXPECT_NEAR(rows.front().t_s, r.grid_s.front(), 1e-9);
  expect_offline_rows(rows, r);
  // Each row's segment orientations (the skeleton view's) give that row's angles, and each
  // segment's Y axis (up along it) is vertical in the pose, whatever the sensor's mounting.
  double seg_worst = 0.0, pose_tilt = 0.0;
  std::size_t seg_checked = 0;
  for (const LiveRow& row : rows) {
    ASSERT_EQ(row.segment_q.size(), cfg.segments.size());
    std::size_t col = 0;
    for (const JointConfig& j : cfg.joints) {
      const auto& qp = row.segment_q[j.parent];
      const auto& qc = row.segment_q[j.child];
      if (qp.allFinite() && qc.allFinite()) {
        const std::vector<double> a = joint_angles(j.type, j.side, qp, qc);
        for (std::size_t i = 0; i < j.angles.size(); ++i)
          seg_worst = std::max(seg_worst, std::fabs(a[j.angles[i]] / kDeg - row.angles_deg[col + i]));
        ++seg_checked;
      }
      col += j.angles.size();
    }
    if (std::fabs(row.t_s - (cfg.calibration_start_s + cfg.still_s / 2)) < 0.005)
      for (const auto& q : row.segment_q)
        pose_tilt = std::max(pose_tilt, std::acos(std::min(1.0, marg::rotate_to_earth(q, Vec3d(0, 1, 0)).z())) / kDeg);
  }
  std::printf("segment orientations: angles from them within %.2e deg of the row's, Y axes %.3f deg from vertical "
              "in the pose\n", seg_worst, pose_tilt);
  EXPECT_GT(seg_checked, rows.size());
  EXPECT_LT(seg_worst, 1e-9);
  EXPECT_LT(pose_tilt, 2.0);
  // Live, the hand's node never sends and the forearm's stops for 3 s, 10 s into the capture:
  // the wrist stays empty, the elbow is empty inside the gap (its rows go out 0.2 s after
  // their time without the forearm) while the shoulder goes on, and before the gap the angles
  // are those of the full run.
  const double t_cut = items.front().t_host + 10.0;
  LiveBody gappy;
  ASSERT_TRUE(gappy.init(cfg, PipelineOptions{}, 0.2, err)) << err;
  std::vector<LiveRow> grows;
  next_poll = items.front().t_host;
  for (const LiveItem& it : items) {
    if (it.t_host >= next_poll) {
      ASSERT_TRUE(gappy.poll(it.t_host, grows, err)) << err;
      next_poll += 0.01;
    }
    if (it.node == 4 || (it.node == 3 && it.t_host > t_cut && it.t_host < t_cut + 3.0)) continue;
    gappy.add(it.node, it.row.t_s, it.t_host, it.row);
  }
  ASSERT_TRUE(gappy.finish(grows, err)) << err;
  EXPECT_FALSE(gappy.nodes()[3].present);
  EXPECT_EQ(gappy.nodes()[2].restarts, 1u);
  EXPECT_EQ(gappy.late_samples(), 0u);
  std::size_t c_elbow = 0, c_shoulder = 0, c_wrist = 0;
  for (std::size_t c = 0; c < r.columns.size(); ++c) {
    if (r.columns[c] == "elbow_r_flexion") c_elbow = c;
    if (r.columns[c] == "shoulder_r_elevation") c_shoulder = c;
    if (r.columns[c] == "wrist_r_flexion") c_wrist = c;
  }
  // Without the hand the grid spans the other three nodes: rows matched by their instant.
  ASSERT_GT(grows.size(), rows.size() * 9 / 10);
  const long k_first = std::lround(rows.front().t_s * 100.0);
  std::size_t in_gap = 0, compared = 0;
  double before = 0.0;
  for (std::size_t g = 0; g < grows.size(); ++g) {
    const std::vector<double>& a = grows[g].angles_deg;
    const long k = std::lround(grows[g].t_s * 100.0) - k_first;
    ASSERT_TRUE(k >= 0 && k < static_cast<long>(rows.size())) << grows[g].t_s;
    const LiveRow& full = rows[static_cast<std::size_t>(k)];
    ASSERT_NEAR(full.t_s, grows[g].t_s, 1e-9);
    EXPECT_TRUE(std::isnan(a[c_wrist])) << g;
    if (grows[g].t_s > t_cut + 0.05 && grows[g].t_s < t_cut + 2.95) {
      ++in_gap;
      EXPECT_TRUE(std::isnan(a[c_elbow])) << grows[g].t_s;
      EXPECT_TRUE(std::isfinite(a[c_shoulder])) << grows[g].t_s;
    } else if (grows[g].t_s < t_cut && std::isfinite(full.angles_deg[c_elbow])) {
      ++compared;
      before = std::max(before, std::fabs(a[c_elbow] - full.angles_deg[c_elbow]));
      before = std::max(before, std::fabs(a[c_shoulder] - full.angles_deg[c_shoulder]));
    }
  }
  EXPECT_GT(in_gap, 280u);
  EXPECT_GT(compared, 500u);
  EXPECT_LT(before, 1e-9);
  // A pose window after the end: nothing goes out, and the end refuses as marg-body does.
  BodyConfig late = cfg;
  late.calibration_start_s = 1e6;
  LiveBody never;
  ASSERT_TRUE(never.init(late, PipelineOptions{}, 0.2, err)) << err;
  rows.clear();
  for (std::size_t i = 0; i < 2000; ++i) {
    never.add(items[i].node, items[i].row.t_s, items[i].t_host, items[i].row);
    ASSERT_TRUE(never.poll(items[i].t_host, rows, err)) << err;
  }
  never.add(42, 1.0, 1.0, items[0].row);  // a node the config does not list: counted
  EXPECT_EQ(never.unknown_samples(), 1u);
  EXPECT_TRUE(rows.empty());
  EXPECT_FALSE(never.finish(rows, err));
  EXPECT_TRUE(never.refused());
  EXPECT_NE(err.find("only 0.00 s of data in the pose window"), std::string::npos) << err;
}

TEST_F(BodyPipeline, LiveCalibrateNowRetriesAfterARefusalAndKeepsTheCalibrationWhenRefusedAgain) {
  // marg-recv's "calibrate now" on LiveBody: the config's window lies before the data, so the
  // first calibration refuses and nothing is held; a window requested at run time on the
  // still pose (the one marg-body uses) is accepted, and the rows are marg-body's; a window
  // requested 10 s in, in the movement, is refused and the rows go on with that calibration.
  const BodyConfig cfg = config();
  PipelineResult r;
  const std::vector<LiveItem> items = offline_and_live_items(cfg, r);
  ASSERT_FALSE(items.empty());
  std::string err;
  ASSERT_LT(items.front().t_host + 0.1, cfg.calibration_start_s);  // time to ask for it
  BodyConfig early = cfg;
  early.calibration_start_s = items.front().t_host - 10.0;
  LiveBody live;
  ASSERT_TRUE(live.init(early, PipelineOptions{}, 0.2, err)) << err;
  std::vector<LiveRow> rows;
  std::vector<std::string> refusals;
  const double t_move = items.front().t_host + 10.0;
  bool asked_pose = false, asked_move = false;
  std::size_t rows_before_accept = 0, rows_at_move = 0;
  double next_poll = items.front().t_host;
  for (const LiveItem& it : items) {
    if (it.t_host >= next_poll) {
      const double now = it.t_host;
      if (!live.poll(now, rows, err)) refusals.push_back(err);
      if (!live.calibrated()) rows_before_accept = rows.size();
      if (!asked_pose && live.refused()) {
        EXPECT_FALSE(live.request_pose(now, now - 0.5, err));  // its samples were not kept
        EXPECT_NE(err.find("must start at or after now"), std::string::npos) << err;
        ASSERT_TRUE(live.request_pose(now, cfg.calibration_start_s, err)) << err;
        asked_pose = true;
      }
      if (live.pose_pending() && now > live.pose_start_s() + 0.5) {
        EXPECT_FALSE(live.request_pose(now, now + 1.0, err));  // the window runs
        EXPECT_NE(err.find("has started and is not decided yet"), std::string::npos) << err;
      }
      if (!asked_move && now >= t_move) {
        ASSERT_TRUE(live.calibrated());
        ASSERT_TRUE(live.request_pose(now, now + 0.5, err)) << err;
        asked_move = true;
        rows_at_move = rows.size();
      }
      next_poll += 0.01;
    }
    live.add(it.node, it.row.t_s, it.t_host, it.row);
  }
  ASSERT_TRUE(live.finish(rows, err)) << err;
  ASSERT_EQ(refusals.size(), 2u);
  EXPECT_NE(refusals[0].find("only 0.00 s of data in the pose window"), std::string::npos) << refusals[0];
  EXPECT_NE(refusals[1].find("not still in the pose window"), std::string::npos) << refusals[1];
  EXPECT_EQ(live.poses_accepted(), 1u);
  EXPECT_EQ(live.poses_refused(), 2u);
  EXPECT_TRUE(live.calibrated());
  EXPECT_TRUE(live.refused());  // the last attempt
  EXPECT_EQ(rows_before_accept, 0u);
  EXPECT_DOUBLE_EQ(live.heading_deg(), r.heading_deg);
  // Every row is marg-body's at its instant (the same calibration), before and after the
  // refused re-calibration.
  ASSERT_GT(rows.size(), r.grid_s.size() * 9 / 10);
  ASSERT_GT(rows.size(), rows_at_move + 300);  // rows after the refused window (3 s and more)
  expect_offline_rows(rows, r);
}

TEST(BodyEvalJoints, ScoresAcrossTheWrapAndCountsWhatItSkips) {
  marg_eval::JointTable truth, est;
  truth.columns = {"a_x"};
  truth.t = {0.0, 1.0, 2.0};
  truth.v = {{170.0}, {-170.0}, {-160.0}};  // crosses ±180° between 0 and 1 s
  est.columns = {"a_x", "b_y"};
  est.t = {-0.5, 0.5, 1.5, 2.5};
  est.v = {{0.0, 0.0}, {180.0, 1.0}, {std::nan(""), 1.0}, {0.0, 1.0}};
  std::vector<marg_eval::JointScore> s;
  std::vector<std::string> unmatched;
  std::string err;
  ASSERT_TRUE(marg_eval::score_joints(est, truth, -10.0, s, unmatched, err)) << err;
  ASSERT_EQ(s.size(), 1u);
  EXPECT_NEAR(s[0].rmse_deg, 0.0, 1e-9);  // 180 against the midpoint of 170 and −170
  EXPECT_EQ(s[0].rows, 1u);
  EXPECT_EQ(s[0].skipped, 3u);  // before the truth, NaN, after the truth
  EXPECT_EQ(unmatched, std::vector<std::string>{"b_y"});
  const std::string p = dir_of("joints") + "/bad.csv";
  std::ofstream(p) << "t,a_x\n0,1\n0,2\n";
  EXPECT_FALSE(marg_eval::read_joint_table(p, truth, err));
  EXPECT_EQ(err, p + ":3: time does not increase");
  std::ofstream(p) << "t,a_x\n0,x\n";
  EXPECT_FALSE(marg_eval::read_joint_table(p, truth, err));
  EXPECT_EQ(err, p + ":2: 'x' is not a number");
  // An infinite cell is refused (it once hung the angle wrap); nan stays a gap.
  std::ofstream(p) << "t,a_x\n0,nan\n1,inf\n";
  EXPECT_FALSE(marg_eval::read_joint_table(p, truth, err));
  EXPECT_EQ(err, p + ":3: 'inf' is infinite (a gap is nan)");
  // A huge finite angle is wrapped in one step, not 1e297 loop turns.
  marg_eval::JointTable huge;
  huge.columns = {"a_x"};
  huge.t = {0.0, 1.0};
  huge.v = {{1e300}, {1e300}};
  ASSERT_TRUE(marg_eval::score_joints(huge, huge, -10.0, s, unmatched, err)) << err;
  EXPECT_EQ(s[0].rows, 2u);
  EXPECT_NEAR(s[0].rmse_deg, 0.0, 1e-9);
}

// The functional calibration (pipeline.hpp) on upper-limb-reach with three calibration
// flexions after the pose and the pose held imperfectly (the upper arm turned 15° about its
// long axis): the capture is written once per ctest run by body_scenario_fixture_fc.
class BodyFunctional : public BodyPipeline {
 protected:
  static std::string fdir;
  static void SetUpTestSuite() {
    BodyPipeline::SetUpTestSuite();
    LimbScenarioOptions o;
    o.seed = 2;
    o.motion_s = MARG_BODY_TEST_FC_MOTION_S;
    o.rate_hz = MARG_BODY_TEST_RATE_HZ;
    o.calib_flexions = 3;
    o.pose_axial_deg = 15.0;
    fdir = capture_once("ulr_fc", o);
  }
  static BodyConfig fconfig() {
    BodyConfig c;
    std::string err;
    EXPECT_TRUE(load_body_config(fdir + "/body.json", c, err)) << err;
    return c;
  }
  static Vec3d true_axis(int node) { return true_hinge_axis(fdir, node); }
  static std::map<std::string, double> fscore(const PipelineResult& r) {
    const std::string keep = dir;
    dir = fdir;
    std::map<std::string, double> m = score(r);
    dir = keep;
    return m;
  }
};
std::string BodyFunctional::fdir;

TEST_F(BodyFunctional, RecoversTheElbowAxisWithin2DegreesAndBeatsThePoseAlone) {
  const BodyConfig cfg = fconfig();
  ASSERT_TRUE(cfg.joints[1].functional());
  PreparedCapture prep;
  std::string err;
  ASSERT_TRUE(prepare_capture(cfg, files(fdir), PipelineOptions{}, prep, err)) << err;
  PipelineResult fr, pr;
  ASSERT_TRUE(finish_pipeline(cfg, prep, PipelineOptions{}, fr, err)) << err;
  PipelineOptions pose_only;
  pose_only.functional = false;
  ASSERT_TRUE(finish_pipeline(cfg, prep, pose_only, pr, err)) << err;
  EXPECT_TRUE(pr.functional.empty());
  ASSERT_EQ(fr.functional.size(), 1u);
  const FunctionalReport& f = fr.functional[0];
  ASSERT_TRUE(f.applied) << f.reason;
  const double e_parent = axis_angle_deg(f.axis_parent, true_axis(2)), e_child = axis_angle_deg(f.axis_child, true_axis(3));
  const std::map<std::string, double> fs = fscore(fr), ps = fscore(pr);
  std::printf("functional elbow: axis error upper arm %.2f deg, forearm %.2f deg; residual %.2f dps, conditioning %.4f, "
              "flexion range %.1f deg, mountings moved %.1f / %.1f deg\n",
              e_parent, e_child, f.residual_dps, f.conditioning, f.flexion_range_deg, f.parent_change_deg,
              f.child_change_deg);
  std::printf("RMSE functional / pose only: elbow flexion %.3f / %.3f, pronation %.3f / %.3f, shoulder elevation %.3f / %.3f, "
              "shoulder rotation_xzy %.3f / %.3f deg\n",
              fs.at("elbow_r_flexion"), ps.at("elbow_r_flexion"), fs.at("elbow_r_pronation"), ps.at("elbow_r_pronation"),
              fs.at("shoulder_r_elevation"), ps.at("shoulder_r_elevation"), fs.at("shoulder_r_rotation_xzy"),
              ps.at("shoulder_r_rotation_xzy"));
  EXPECT_LT(e_parent, 2.0);
  EXPECT_LT(e_child, 2.0);
  EXPECT_GT(f.samples, 500u);
  // The scenario's flexions go 0–100° (the gyros' integral, so within a few degrees).
  EXPECT_NEAR(f.flexion_range_deg, 100.0, 5.0);
  // Each mounting moved by about the pose's 15° error (plus what the pose alone got wrong).
  EXPECT_GT(f.parent_change_deg, 10.0);
  EXPECT_GT(f.child_change_deg, 10.0);
  // The issue's targets with the functional step; the pose alone misses pronation.
  EXPECT_LE(fs.at("elbow_r_flexion"), 2.0);
  EXPECT_LE(fs.at("elbow_r_pronation"), 3.0);
  EXPECT_LE(fs.at("shoulder_r_elevation"), 3.0);
  EXPECT_GT(ps.at("elbow_r_pronation"), 6.0);
  EXPECT_LT(fs.at("elbow_r_pronation"), ps.at("elbow_r_pronation") / 2.0);
  EXPECT_LT(fs.at("elbow_r_flexion"), ps.at("elbow_r_flexion"));
  EXPECT_LT(fs.at("shoulder_r_rotation_xzy"), ps.at("shoulder_r_rotation_xzy") / 2.0);

  // marg-recv --body runs the same step: LiveBody on the same samples gives the same rows
  // and the same report, and no row goes out before the flexion window has ended.
  const PipelineResult& r = fr;  // what run_pipeline gives: prepare_capture + finish_pipeline
  LiveBody live;
  ASSERT_TRUE(live.init(cfg, PipelineOptions{}, 0.2, err)) << err;
  std::vector<LiveRow> rows;
  std::size_t rows_before = 0;
  const std::string keep = dir;
  dir = fdir;
  const std::vector<LiveItem> items = live_items(cfg, r);
  dir = keep;
  ASSERT_FALSE(items.empty());
  double next_poll = items.front().t_host;
  for (const LiveItem& it : items) {
    if (it.t_host >= next_poll) {
      ASSERT_TRUE(live.poll(it.t_host, rows, err)) << err;
      if (it.t_host < cfg.calibration_end_s()) rows_before = rows.size();
      next_poll += 0.01;
    }
    live.add(it.node, it.row.t_s, it.t_host, it.row);
  }
  ASSERT_TRUE(live.finish(rows, err)) << err;
  EXPECT_EQ(rows_before, 0u);
  ASSERT_TRUE(live.calibrated());
  // The live guide's progress in the window: the three flexions counted, and the largest turn
  // between the two sensors' orientations near the gyros' flexion range.
  ASSERT_EQ(live.flexion_progress().size(), cfg.joints.size());
  const FlexionProgress& fp = live.flexion_progress()[1];
  std::printf("live flexion progress: %d flexions, %.1f deg seen (the step's range %.1f deg)\n", fp.flexions, fp.seen_deg,
              f.flexion_range_deg);
  EXPECT_EQ(fp.flexions, 3);
  EXPECT_NEAR(fp.seen_deg, f.flexion_range_deg, 5.0);
  EXPECT_EQ(live.flexion_progress()[0].flexions, 0);  // the shoulder has no flexion window
  ASSERT_EQ(live.functional().size(), 1u);
  EXPECT_TRUE(live.functional()[0].applied);
  EXPECT_LT((live.functional()[0].axis_parent - f.axis_parent).norm(), 1e-12);
  EXPECT_LT((live.functional()[0].axis_child - f.axis_child).norm(), 1e-12);
  ASSERT_EQ(rows.size(), r.grid_s.size());
  double worst = 0.0;
  std::size_t nan_mismatch = 0;
  for (std::size_t g = 0; g < rows.size(); ++g)
    for (std::size_t c = 0; c < r.columns.size(); ++c) {
      const double a = rows[g].angles_deg[c], b = r.angles_deg[g][c];
      if (std::isnan(a) != std::isnan(b)) ++nan_mismatch;
      else if (!std::isnan(a)) worst = std::max(worst, std::fabs(a - b));
    }
  EXPECT_EQ(nan_mismatch, 0u);
  EXPECT_LT(worst, 1e-9);

  // A later pose ("calibrate now": the still end of the capture, the arm turned 15° again as
  // the movement fades) keeps the axes found once and builds the mountings from them again.
  LimbScenarioOptions lo;
  lo.motion_s = MARG_BODY_TEST_FC_MOTION_S;
  lo.calib_flexions = 3;
  // The last 2 s are still: a 1.5 s pose there ends before the data do (it must, to be decided).
  BodyConfig short_pose = cfg;
  short_pose.still_s = 1.5;
  const double t_again = limb_duration(lo) - 1.8;
  LiveBody again;
  ASSERT_TRUE(again.init(short_pose, PipelineOptions{}, 0.2, err)) << err;
  std::vector<LiveRow> rows2;
  bool requested = false;
  next_poll = items.front().t_host;
  for (const LiveItem& it : items) {
    if (it.t_host >= next_poll) {
      ASSERT_TRUE(again.poll(it.t_host, rows2, err)) << err;
      if (again.calibrated() && !requested) {
        ASSERT_TRUE(again.request_pose(it.t_host, t_again, err)) << err;
        requested = true;
      }
      next_poll += 0.01;
    }
    again.add(it.node, it.row.t_s, it.t_host, it.row);
  }
  ASSERT_TRUE(again.finish(rows2, err)) << err;
  EXPECT_TRUE(requested);
  EXPECT_EQ(again.poses_accepted(), 2u);
  ASSERT_EQ(again.functional().size(), 1u);
  const FunctionalReport& f2 = again.functional()[0];
  EXPECT_TRUE(f2.applied) << f2.reason;
  EXPECT_LT((f2.axis_parent - f.axis_parent).norm(), 1e-12);
  EXPECT_LT((f2.axis_child - f.axis_child).norm(), 1e-12);
  std::printf("the later pose: mountings moved %.1f / %.1f deg from its own pose's\n", f2.parent_change_deg,
              f2.child_change_deg);
  EXPECT_GT(f2.parent_change_deg, 10.0);
  EXPECT_GT(f2.child_change_deg, 10.0);
}

TEST_F(BodyFunctional, RefusesTooLittleFlexionANonHingeAndAStillParent) {
  BodyConfig cfg = fconfig();
  PreparedCapture prep;
  std::string err;
  ASSERT_TRUE(prepare_capture(cfg, files(fdir), PipelineOptions{}, prep, err)) << err;
  PipelineResult r;
  const auto refusal = [&](double from, double to, const PipelineOptions& o) {
    BodyConfig c = cfg;
    c.joints[1].flexion_start_s = from;
    c.joints[1].flexion_end_s = to;
    std::string e;
    EXPECT_FALSE(finish_pipeline(c, prep, o, r, e));
    return e;
  };
  // The window over the still pose: nothing to find an axis from.
  std::string e = refusal(0.5, 3.5, PipelineOptions{});
  EXPECT_EQ(e.rfind("calibration: functional, joint elbow_r: hinge axis: too little flexion", 0), 0u) << e;
  // Over the movement the forearm also pronates and the wrist moves: not a hinge.
  const double move = cfg.joints[1].flexion_end_s + 0.5;
  e = refusal(move + 1.0, move + 4.0, PipelineOptions{});
  EXPECT_NE(e.find("not a hinge between these sensors"), std::string::npos) << e;
  // The flexions themselves, but more range asked than they have (marg-body --min-flexion).
  PipelineOptions more;
  more.functional_opts.min_flexion_deg = 150.0;
  e = refusal(cfg.joints[1].flexion_start_s, cfg.joints[1].flexion_end_s, more);
  EXPECT_NE(e.find("too little flexion in the window"), std::string::npos) << e;
  EXPECT_NE(e.find("need 150.0"), std::string::npos) << e;
  std::printf("refusals: %s\n", e.c_str());

  // The parent held still while the child flexes about its sensor's z: the child's axis is
  // found, the parent's is not determined by the gyros: refused, naming the segment to move.
  const std::string two = R"({"segments": [{"name": "upper_arm_r", "node": 2, "side": "right"},
    {"name": "forearm_r", "node": 3, "side": "right"}],
    "joints": [{"name": "elbow_r", "type": "elbow", "kind": "hinge", "parent": "upper_arm_r", "child": "forearm_r",
                "flexion_window": {"start_s": 3, "end_s": 10}}],
    "heading": {"segment": "upper_arm_r", "axis": "+x"}, "calibration": {"start_s": 0, "still_s": 2}})";
  BodyConfig c2;
  ASSERT_TRUE(parse_body_config(two, "two.json", c2, err)) << err;
  std::vector<NodeSeries> data(2);
  for (int k = 0; k <= 1000; ++k) {
    const double t = 0.01 * k;
    const double rate = t > 3.0 ? 50.0 * kDeg * (2.0 * 3.14159265358979323846 / 2.5) * std::sin(2.0 * 3.14159265358979323846 * (t - 3.0) / 2.5) : 0.0;
    for (NodeSeries& d : data) {
      d.raw_t_host.push_back(t);
      d.acc.push_back(Vec3d(0.0, 9.81, 0.0));
    }
    const Vec3d noise(0.2 * kDeg * std::sin(7.1 * t), 0.2 * kDeg * std::sin(5.3 * t + 1.0), 0.2 * kDeg * std::sin(3.7 * t + 2.0));
    data[0].gyr.push_back(noise);
    data[1].gyr.push_back(Vec3d(0.0, 0.0, rate) + noise);
  }
  std::vector<NodeReport> nodes(2);
  for (NodeReport& n : nodes) n.present = true;
  PoseCalibration cal;
  cal.mount.assign(2, marg::quat_identity<double>());
  ASSERT_FALSE(calibrate_functional(c2, data, PipelineOptions{}, nodes, cal, err));
  EXPECT_EQ(err.rfind("calibration: functional, joint elbow_r: the axis is not determined", 0), 0u) << err;
  EXPECT_NE(err.find("move the upper_arm_r too while flexing"), std::string::npos) << err;
  std::printf("still parent: %s\n", err.c_str());
}

// marg-scenario --name gait-knee: the leg's truth spans what the header says, and marg-body's
// hip, knee (Grood & Suntay) and ankle angles follow it with the pose calibration alone.
TEST(BodyGait, KneeHipAndAnkleAnglesAgainstTheTruth) {
  LimbScenarioOptions o;
  o.seed = 1;
  o.motion_s = MARG_BODY_TEST_FC_MOTION_S;
  o.rate_hz = MARG_BODY_TEST_RATE_HZ;
  const std::string d = dir_of("gait");
  std::string err;
  ASSERT_TRUE(write_gait_knee(o, d, err)) << err;
  BodyConfig cfg;
  ASSERT_TRUE(load_body_config(d + "/body.json", cfg, err)) << err;
  ASSERT_EQ(cfg.segments.size(), 4u);
  EXPECT_EQ(cfg.segments[0].name, "pelvis");
  const std::vector<std::string> want{"hip_r_flexion", "hip_r_adduction", "hip_r_rotation", "knee_r_flexion",
                                      "knee_r_rotation", "ankle_r_dorsiflexion", "ankle_r_inversion"};
  EXPECT_EQ(cfg.joint_columns(), want);
  marg_eval::JointTable truth;
  ASSERT_TRUE(marg_eval::read_joint_table(d + "/truth_joints.csv", truth, err)) << err;
  ASSERT_EQ(truth.columns, want);
  std::vector<double> lo(want.size(), 1e9), hi(want.size(), -1e9);
  for (const auto& row : truth.v)
    for (std::size_t c = 0; c < want.size(); ++c) {
      lo[c] = std::min(lo[c], row[c]);
      hi[c] = std::max(hi[c], row[c]);
    }
  EXPECT_NEAR(lo[3], 0.0, 0.01);  // knee straight in the pose
  EXPECT_GT(hi[3], 60.0);         // the swing
  EXPECT_GT(hi[0], 29.0);
  EXPECT_LT(lo[0], -9.0);
  EXPECT_GT(hi[5], 7.0);
  EXPECT_LT(lo[5], -12.0);
  PipelineResult r;
  ASSERT_TRUE(run_pipeline(cfg, {d + "/node1.csv", d + "/node2.csv", d + "/node3.csv", d + "/node4.csv"},
                           PipelineOptions{}, r, err))
      << err;
  marg_eval::JointTable est;
  est.columns = r.columns;
  est.t = r.grid_s;
  est.v = r.angles_deg;
  std::vector<marg_eval::JointScore> s;
  std::vector<std::string> unmatched;
  ASSERT_TRUE(marg_eval::score_joints(est, truth, 0.0, s, unmatched, err)) << err;
  std::map<std::string, double> m;
  for (const auto& x : s) {
    m[x.column] = x.rmse_deg;
    EXPECT_GE(static_cast<double>(x.rows), 0.95 * static_cast<double>(est.t.size())) << x.column;
  }
  std::printf("gait-knee RMSE: knee flexion %.3f, knee rotation %.3f, hip flexion %.3f, ankle dorsiflexion %.3f deg\n",
              m["knee_r_flexion"], m["knee_r_rotation"], m["hip_r_flexion"], m["ankle_r_dorsiflexion"]);
  EXPECT_LT(m["knee_r_flexion"], 2.0);  // bounds: about twice the measured (the note has them)
  EXPECT_LT(m["knee_r_rotation"], 3.0);
  EXPECT_LT(m["hip_r_flexion"], 1.5);
  EXPECT_LT(m["ankle_r_dorsiflexion"], 1.5);
  // Options that belong to the arm are refused.
  o.pose_axial_deg = 5.0;
  EXPECT_FALSE(write_gait_knee(o, d, err));
  EXPECT_EQ(err, "gait-knee has no pose error or forearm magnet");
}

// gait-knee with three knee flexions after the pose (the thigh swinging): the functional step
// finds the knee's axis in the shank's sensor frame within 2° and the thigh's within 4°.
TEST(BodyGait, KneeAxisFromCalibrationFlexions) {
  LimbScenarioOptions o;
  o.seed = 2;
  o.motion_s = MARG_BODY_TEST_FC_MOTION_S;
  o.rate_hz = MARG_BODY_TEST_RATE_HZ;
  o.calib_flexions = 3;
  const std::string d = dir_of("gait_fc");
  std::string err;
  ASSERT_TRUE(write_gait_knee(o, d, err)) << err;
  BodyConfig cfg;
  ASSERT_TRUE(load_body_config(d + "/body.json", cfg, err)) << err;
  ASSERT_TRUE(cfg.joints[1].functional());
  EXPECT_EQ(cfg.joints[1].flexion_end_s, 11.5);
  PipelineResult r;
  ASSERT_TRUE(run_pipeline(cfg, {d + "/node1.csv", d + "/node2.csv", d + "/node3.csv", d + "/node4.csv"},
                           PipelineOptions{}, r, err))
      << err;
  ASSERT_EQ(r.functional.size(), 1u);
  const FunctionalReport& f = r.functional[0];
  ASSERT_TRUE(f.applied) << f.reason;
  const double e_thigh = axis_angle_deg(f.axis_parent, true_hinge_axis(d, 2));
  const double e_shank = axis_angle_deg(f.axis_child, true_hinge_axis(d, 3));
  std::printf("knee axis error: thigh %.2f deg, shank %.2f deg; residual %.2f dps, conditioning %.4f, flexion range %.1f deg\n",
              e_thigh, e_shank, f.residual_dps, f.conditioning, f.flexion_range_deg);
  // Bounds from seeds 1-5 (the note): the thigh 1.4-3.2° (its soft tissue slides with the
  // knee), the shank 0.35-0.92°.
  EXPECT_LT(e_thigh, 4.0);
  EXPECT_LT(e_shank, 2.0);
  EXPECT_NEAR(f.flexion_range_deg, 100.0, 5.0);
}

// marg-body --plot: one PNG per joint from joints.csv, by gnuplot (skipped, saying what to
// install, where gnuplot is missing); a gnuplot that is not there is refused by name.
TEST(BodyPlots, OnePngPerJointFromJointsCsv) {
  const std::string text = R"({"segments": [{"name": "upper_arm_r", "node": 2, "side": "right"},
    {"name": "forearm_r", "node": 3, "side": "right"}, {"name": "hand_r", "node": 4, "side": "right"}],
    "joints": [{"name": "elbow_r", "type": "elbow", "kind": "2dof", "parent": "upper_arm_r", "child": "forearm_r"},
               {"name": "wrist_r", "type": "wrist", "kind": "hinge", "parent": "forearm_r", "child": "hand_r"}],
    "heading": {"segment": "upper_arm_r", "axis": "+x"}})";
  BodyConfig cfg;
  std::string err;
  ASSERT_TRUE(parse_body_config(text, "plot.json", cfg, err)) << err;
  const std::string d = dir_of("plots");
  const std::string csv = d + "/joints.csv";
  {
    std::ofstream f(csv);
    f << "t";
    for (const std::string& c : cfg.joint_columns()) f << "," << c;
    f << "\n";
    for (int k = 0; k < 300; ++k) {
      const double t = 0.01 * k;
      if (k >= 100 && k < 120) f << t << ",nan,nan,nan\n";  // a gap
      else f << t << "," << 60.0 * (1.0 - std::cos(t * 3.0)) << "," << 20.0 * std::sin(t) << "," << 5.0 * t << "\n";
    }
  }
  ::setenv("MARG_GNUPLOT", "/nonexistent/gnuplot", 1);
  std::vector<std::string> pngs;
  EXPECT_FALSE(plot_joints(cfg, csv, d, pngs, err));
  ::unsetenv("MARG_GNUPLOT");
  EXPECT_NE(err.find("MARG_GNUPLOT=/nonexistent/gnuplot is not an executable"), std::string::npos) << err;
  std::string gp;
  if (!marg_eval::find_gnuplot(gp, err)) GTEST_SKIP() << err;
  ASSERT_TRUE(plot_joints(cfg, csv, d, pngs, err)) << err;
  ASSERT_EQ(pngs.size(), 2u);
  for (const std::string& p : pngs) {
    std::ifstream f(p, std::ios::binary);
    std::string png((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    EXPECT_GT(png.size(), 5000u) << p;
    EXPECT_EQ(png.substr(1, 3), "PNG") << p;
    EXPECT_FALSE(std::filesystem::exists(p.substr(0, p.size() - 4) + ".gp")) << "the script is removed after a good run";
  }
  EXPECT_EQ(pngs[0], d + "/elbow_r.png");
}
