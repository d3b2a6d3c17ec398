// BodyOutput (marg-recv --body): the live page's `body` event through the guided calibration
// of a capture with a functional step (marg-scenario's upper-limb-reach with three elbow
// flexions after the pose), fed as marg-recv feeds it: the pose step, then the flexion window
// with its progress, then the outcome with the functional step's report.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include "marg_body/config.hpp"
#include "marg_body/limb_scenario.hpp"
#include "marg_body/pipeline.hpp"
#include "marg_host/recording.hpp"
#include "marg_recv/body_out.hpp"

namespace {

struct ViewItem {
  double t_host;
  int node;
  marg_host::RecordingRow row;
};

std::string field(const std::string& json, const std::string& key) {
  const std::regex re("\"" + key + "\":(\"[^\"]*\"|[^,}\\]]*)");
  std::smatch m;
  return std::regex_search(json, m, re) ? m[1].str() : std::string();
}

}  // namespace

TEST(BodyView, GuidesThePoseThenTheFlexionsWithTheirProgressThenShowsTheFunctionalStep) {
  const std::string d =
      (std::filesystem::temp_directory_path() / ("marg_body_view_" + std::to_string(::getpid()))).string();
  std::filesystem::create_directories(d);
  marg_body::LimbScenarioOptions o;
  o.seed = 2;
  o.motion_s = 1.0;
  o.rate_hz = 100.0;
  o.calib_flexions = 3;
  std::string err;
  ASSERT_TRUE(marg_body::write_upper_limb_reach(o, d, err)) << err;
  marg_body::BodyConfig cfg;
  ASSERT_TRUE(marg_body::load_body_config(d + "/body.json", cfg, err)) << err;
  std::vector<std::string> files;
  for (const auto& s : cfg.segments) files.push_back(d + "/node" + std::to_string(s.node) + ".csv");
  // Each sample's time on the receiver's clock: the offline clock fit's (as marg-body's).
  marg_body::PipelineResult r;
  ASSERT_TRUE(marg_body::run_pipeline(cfg, files, marg_body::PipelineOptions{}, r, err)) << err;
  ASSERT_EQ(r.functional.size(), 1u);
  ASSERT_TRUE(r.functional[0].applied) << r.functional[0].reason;
  std::vector<ViewItem> items;
  for (std::size_t s = 0; s < files.size(); ++s) {
    marg_host::RecordingReader rd;
    ASSERT_TRUE(rd.open(files[s])) << rd.error().str();
    marg_host::RecordingRow row;
    while (rd.next(row)) items.push_back({r.nodes[s].fit.host_at(row.t_s), cfg.segments[s].node, row});
  }
  std::stable_sort(items.begin(), items.end(), [](const ViewItem& a, const ViewItem& b) { return a.t_host < b.t_host; });

  marg_recv::BodyOutput out;
  ASSERT_TRUE(out.open(d + "/body.json", d + "/joints.csv", 0.1, err)) << err;
  std::vector<std::string> states;
  std::vector<std::string> flex_says;
  int most_flexions = 0;
  double next_poll = items.front().t_host;
  for (const ViewItem& it : items) {
    if (it.t_host >= next_poll) {
      out.poll(it.t_host);
      const std::string j = out.json(it.t_host);
      const std::string state = field(j, "state");
      if (states.empty() || states.back() != state) states.push_back(state);
      if (state == "\"flex\"") {
        flex_says.push_back(field(j, "instruction"));
        most_flexions = std::max(most_flexions, std::atoi(field(j, "flexions").c_str()));
      }
      next_poll += 0.01;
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
  std::filesystem::remove_all(d);

  std::string seen;
  for (const std::string& s : states) seen += s + " ";
  EXPECT_EQ(seen, "\"waiting\" \"hold\" \"flex\" \"checking\" \"accepted\" ");
  // In the window: the instruction counts down with the progress; the three flexions counted.
  ASSERT_FALSE(flex_says.empty());
  EXPECT_EQ(flex_says.front().rfind("\"get ready: in ", 0), 0u) << flex_says.front();  // between pose and flexions
  EXPECT_NE(flex_says.front().find("s, flex elbow_r three times, swinging upper_arm_r too\""), std::string::npos)
      << flex_says.front();
  EXPECT_TRUE(std::regex_search(flex_says.back(),
                                std::regex("^\"flex elbow_r three times, swinging upper_arm_r too: 0\\.[0-9] s to go "
                                           "\\(3 flexions, [0-9]+ deg seen\\)\"$")))
      << flex_says.back();
  EXPECT_EQ(most_flexions, 3);
  // The outcome: the pose accepted with the functional step's report, the range marg-body's.
  char range[32];
  std::snprintf(range, sizeof range, "%.1f", r.functional[0].flexion_range_deg);
  EXPECT_NE(field(last, "instruction").find(std::string("; elbow_r axis from its flexion: range ") + range + " deg"),
            std::string::npos)
      << last;
  EXPECT_EQ(field(last, "applied"), "true") << last;
  EXPECT_EQ(field(last, "range_deg"), range) << last;
  std::printf("flexion window's last instruction: %s\nthe outcome: %s\n", flex_says.back().c_str(),
              field(last, "instruction").c_str());
}
