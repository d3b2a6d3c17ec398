// marg-recv --body's BodyOutput (tools/recv): the live page's `body` event through the guided
// calibration of a capture with a functional step (upper-limb-reach with three elbow flexions
// after the pose: BodyFunctional's capture), fed as marg-recv feeds it: the pose step, then
// the flexion window with its progress, then the outcome with the functional step's report.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include "marg_body/config.hpp"
#include "marg_body/limb_scenario.hpp"
#include "marg_host/recording.hpp"
#include "marg_recv/body_out.hpp"

namespace {

struct ViewItem {
  double t_host;
  int node;
  marg_host::RecordingRow row;
};

// The first value of "key" in a JSON text: a string with its quotes, or a number / literal.
std::string json_field(const std::string& json, const std::string& key) {
  const std::size_t at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return std::string();
  const std::size_t v = at + key.size() + 3;
  const std::size_t end = json[v] == '"' ? json.find('"', v + 1) + 1 : json.find_first_of(",}]", v);
  return json.substr(v, end - v);
}

}  // namespace

TEST(BodyLiveView, GuidesThePoseThenTheFlexionsWithTheirProgressThenShowsTheFunctionalStep) {
  // The capture of BodyFunctional.* (written by the fixture test body_scenario_fixture_fc; run
  // alone, the binary writes it with the same settings).
  const std::string d = std::string(MARG_BODY_TEST_OUT) + "/ulr_fc";
  std::string err;
  if (!std::filesystem::exists(d + "/body.json")) {
    std::filesystem::create_directories(d);
    marg_body::LimbScenarioOptions o;
    o.seed = 2;
    o.motion_s = MARG_BODY_TEST_FC_MOTION_S;
    o.rate_hz = MARG_BODY_TEST_RATE_HZ;
    o.calib_flexions = 3;
    o.pose_axial_deg = 15.0;
    ASSERT_TRUE(marg_body::write_upper_limb_reach(o, d, err)) << err;
  }
  marg_body::BodyConfig cfg;
  ASSERT_TRUE(marg_body::load_body_config(d + "/body.json", cfg, err)) << err;
  std::vector<std::string> files;
  for (const auto& s : cfg.segments) files.push_back(d + "/node" + std::to_string(s.node) + ".csv");
  // Each sample's time on the receiver's clock: a straight line through the node's sync pairs
  // (node stamp, arrival), the 32-bit stamp unwrapped.
  std::vector<ViewItem> items;
  for (std::size_t s = 0; s < files.size(); ++s) {
    std::FILE* f = std::fopen((files[s].substr(0, files[s].size() - 4) + ".sync.csv").c_str(), "r");
    ASSERT_NE(f, nullptr);
    double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0, wrap = 0, prev = -1;
    unsigned long long us = 0;
    double host = 0;
    char line[128];
    while (std::fgets(line, sizeof line, f) != nullptr) {
      if (std::sscanf(line, "%llu,%lf", &us, &host) != 2) continue;
      if (static_cast<double>(us) < prev) wrap += 4294967296.0;
      prev = static_cast<double>(us);
      const double x = (static_cast<double>(us) + wrap) * 1e-6;
      sx += x; sy += host; sxx += x * x; sxy += x * host; n += 1;
    }
    std::fclose(f);
    ASSERT_GT(n, 10);
    const double b = (n * sxy - sx * sy) / (n * sxx - sx * sx), a = (sy - b * sx) / n;
    marg_host::RecordingReader rd;
    ASSERT_TRUE(rd.open(files[s])) << rd.error().str();
    marg_host::RecordingRow row;
    // The recording's t is the unwrapped stamp from the first sync pair's count on.
    while (rd.next(row)) items.push_back({a + b * row.t_s, cfg.segments[s].node, row});
  }
  std::stable_sort(items.begin(), items.end(), [](const ViewItem& a, const ViewItem& b) { return a.t_host < b.t_host; });

  marg_recv::BodyOutput out;
  ASSERT_TRUE(out.open(d + "/body.json", d + "/live_view_joints.csv", 0.1, err)) << err;
  std::vector<std::string> states;
  std::vector<std::string> flex_says;
  int most_flexions = 0;
  double next_poll = items.front().t_host;
  for (const ViewItem& it : items) {
    if (it.t_host >= next_poll) {
      out.poll(it.t_host);  // marg-recv polls more often; the rows wait either way
      const std::string j = out.json(it.t_host);
      const std::string state = json_field(j, "state");
      if (states.empty() || states.back() != state) states.push_back(state);
      if (state == "\"flex\"") {
        flex_says.push_back(json_field(j, "instruction"));
        most_flexions = std::max(most_flexions, std::atoi(json_field(j, "flexions").c_str()));
      }
      next_poll += 0.1;  // marg-recv pushes the event at 10 Hz
    }
    marg_recv::Sample s;
    s.node = static_cast<std::uint8_t>(it.node);
    s.t_us = std::llround(it.row.t_s * 1e6);
    s.has_raw = true;
    s.flags = it.row.mag_new ? 0u : (1u << 6);
    for (int k = 0; k < 3; ++k) {
      s.gyr_rad_s[k] = it.row.gyr[k];
      s.acc_m_s2[k] = it.row.acc[k];
      s.mag_uT[k] = it.row.mag[k];
    }
    out.on_sample(s, it.t_host);
  }
  ASSERT_TRUE(out.finish());
  const std::string last = out.json(items.back().t_host);

  std::string seen;
  for (const std::string& s : states) seen += s == "\"checking\"" ? "" : s + " ";  // checking: a few ms
  EXPECT_EQ(seen, "\"waiting\" \"hold\" \"flex\" \"accepted\" ");
  // In the window: the instruction counts down with the progress; the three flexions counted.
  ASSERT_FALSE(flex_says.empty());
  EXPECT_EQ(flex_says.front().rfind("\"get ready: in ", 0), 0u) << flex_says.front();  // between pose and flexions
  EXPECT_NE(flex_says.front().find("s, flex elbow_r three times, swinging upper_arm_r too\""), std::string::npos)
      << flex_says.front();
  EXPECT_TRUE(std::regex_search(flex_says.back(),
                                std::regex("^\"flex elbow_r three times, swinging upper_arm_r too: 0\\.[0-9] s to go "
                                           "\\([0-9] flexions, [0-9]+ deg seen\\)\"$")))
      << flex_says.back();
  EXPECT_GE(most_flexions, 2);              // counted while the window ran (shown at 10 Hz)
  EXPECT_EQ(json_field(last, "flexions"), "3");  // and all three by its end
  // The outcome: the pose accepted with the functional step's report: the flexions' range
  // (the scenario's 0-100°, from the gyros).
  const std::string range = json_field(last, "range_deg");
  EXPECT_NEAR(std::atof(range.c_str()), 100.0, 5.0) << last;
  EXPECT_NE(json_field(last, "instruction").find("; elbow_r axis from its flexion: range " + range + " deg, residual "),
            std::string::npos)
      << last;
  EXPECT_EQ(json_field(last, "applied"), "true") << last;
  std::printf("flexion window's last instruction: %s\nthe outcome: %s\n", flex_says.back().c_str(),
              json_field(last, "instruction").c_str());
}
