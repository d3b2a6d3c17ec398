// The filter registry: names, presets, --set mapping and its errors, and every registered
// filter running on the bundled excerpt.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "marg_eval/evaluate.hpp"
#include "marg_eval/filters.hpp"
#include "util.hpp"

namespace {

bool has(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

std::string value_of(const marg_eval::FilterConfig& c, const std::string& key) {
  for (const auto& k : c.keys())
    if (k.key == key) return k.value;
  return "<none>";
}

TEST(EvalFilters, AgofVariantsAreRegistered) {
  const auto names = marg_eval::filter_names();
  EXPECT_TRUE(has(names, "agof"));
  EXPECT_TRUE(has(names, "agof-paper"));
  EXPECT_TRUE(has(names, "agof-aw"));
  std::string error;
  const auto paper = marg_eval::make_filter_config("agof-paper", error);
  const auto aw = marg_eval::make_filter_config("agof-aw", error);
  ASSERT_TRUE(paper && aw);
  EXPECT_EQ(value_of(*paper, "fusion"), "simplified");
  EXPECT_EQ(value_of(*aw, "fusion"), "adaptive");
  EXPECT_EQ(value_of(*paper, "beta"), "0.0756");
  EXPECT_EQ(value_of(*paper, "acc_gate"), "0.25");
  EXPECT_EQ(value_of(*paper, "mag_gate"), "2");
  // Apart from the fusion form, agof-aw is the paper preset.
  auto aw_as_paper = marg_eval::make_filter_config("agof-aw", error);
  ASSERT_TRUE(aw_as_paper->set("fusion", "simplified", error)) << error;
  EXPECT_EQ(aw_as_paper->settings_string(), paper->settings_string());
}

TEST(EvalFilters, UnknownFilterNamesTheRegisteredOnes) {
  std::string error;
  EXPECT_EQ(marg_eval::make_filter_config("madgwick", error), nullptr);
  EXPECT_NE(error.find("unknown filter 'madgwick'"), std::string::npos) << error;
  EXPECT_NE(error.find("agof, agof-imu, agof-paper, agof-aw"), std::string::npos) << error;
}

TEST(EvalFilters, FilterLists) {
  std::vector<std::unique_ptr<marg_eval::FilterConfig>> f;
  std::string error;
  ASSERT_TRUE(marg_eval::parse_filter_list("agof-aw,agof", f, error)) << error;
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0]->name(), "agof-aw");
  EXPECT_FALSE(marg_eval::parse_filter_list("agof", f, error));
  EXPECT_NE(error.find("given twice"), std::string::npos) << error;
  std::vector<std::unique_ptr<marg_eval::FilterConfig>> all;
  ASSERT_TRUE(marg_eval::parse_filter_list("all", all, error)) << error;
  EXPECT_EQ(all.size(), marg_eval::filter_names().size());
  std::vector<std::unique_ptr<marg_eval::FilterConfig>> bad;
  EXPECT_FALSE(marg_eval::parse_filter_list("agof,,agof-aw", bad, error));
}

TEST(EvalFilters, SetMapsKeysToSettings) {
  std::vector<std::unique_ptr<marg_eval::FilterConfig>> f;
  std::string error;
  ASSERT_TRUE(marg_eval::parse_filter_list("agof,agof-paper", f, error)) << error;
  ASSERT_TRUE(marg_eval::apply_set("beta=0.2", f, error)) << error;
  EXPECT_EQ(value_of(*f[0], "beta"), "0.2");
  EXPECT_EQ(value_of(*f[1], "beta"), "0.2");
  ASSERT_TRUE(marg_eval::apply_set("agof-paper:dip_gate_deg=12.5", f, error)) << error;
  EXPECT_EQ(value_of(*f[1], "dip_gate_deg"), "12.5");  // stored in radians, shown in degrees
  EXPECT_NE(value_of(*f[0], "dip_gate_deg"), "12.5");
  ASSERT_TRUE(marg_eval::apply_set("fusion=adaptive", f, error)) << error;
  EXPECT_EQ(value_of(*f[0], "fusion"), "adaptive");
  ASSERT_TRUE(marg_eval::apply_set("stale_mag=0", f, error)) << error;
  EXPECT_EQ(value_of(*f[0], "stale_mag"), "0");
  for (const char* key : {"beta", "zeta", "alpha", "fusion", "acc_gate", "mag_gate", "dip_gate_deg",
                          "max_reject_s", "startup_s", "startup_beta", "stale_mag"})
    EXPECT_NE(value_of(*f[0], key), "<none>") << key;
}

TEST(EvalFilters, SetErrors) {
  std::vector<std::unique_ptr<marg_eval::FilterConfig>> f;
  std::string error;
  ASSERT_TRUE(marg_eval::parse_filter_list("agof", f, error)) << error;
  EXPECT_FALSE(marg_eval::apply_set("gamma=1", f, error));
  EXPECT_NE(error.find("unknown settings key 'gamma'"), std::string::npos) << error;
  EXPECT_NE(error.find("valid keys: fusion, beta,"), std::string::npos) << error;
  EXPECT_FALSE(marg_eval::apply_set("beta=fast", f, error));
  EXPECT_NE(error.find("beta: not a finite number: 'fast'"), std::string::npos) << error;
  EXPECT_FALSE(marg_eval::apply_set("beta=nan", f, error));
  EXPECT_FALSE(marg_eval::apply_set("fusion=kalman", f, error));
  EXPECT_NE(error.find("simplified or adaptive"), std::string::npos) << error;
  EXPECT_FALSE(marg_eval::apply_set("stale_mag=2", f, error));
  EXPECT_FALSE(marg_eval::apply_set("beta", f, error));
  EXPECT_NE(error.find("[FILTER:]KEY=VALUE"), std::string::npos) << error;
  EXPECT_FALSE(marg_eval::apply_set("agof-aw:beta=1", f, error));
  EXPECT_NE(error.find("'agof-aw' is not selected"), std::string::npos) << error;
  std::vector<std::unique_ptr<marg_eval::FilterConfig>> none;
  EXPECT_FALSE(marg_eval::apply_set("beta=1", none, error));
}

TEST(EvalFilters, SetChangesTheRun) {
  marg_eval::Trial trial;
  std::string error;
  ASSERT_TRUE(marg_eval::load_trial(eval_test::excerpt_path(), trial, error)) << error;
  auto a = marg_eval::make_filter_config("agof-paper", error);
  auto b = marg_eval::make_filter_config("agof-paper", error);
  ASSERT_TRUE(b->set("beta", "0.5", error)) << error;
  const auto sa = marg_eval::score_estimates(trial, marg_eval::run_filter(trial, *a));
  const auto sb = marg_eval::score_estimates(trial, marg_eval::run_filter(trial, *b));
  EXPECT_NE(sa.rms.total, sb.rms.total);
  // Runs are deterministic.
  const auto sa2 = marg_eval::score_estimates(trial, marg_eval::run_filter(trial, *a));
  EXPECT_EQ(sa.rms.total, sa2.rms.total);
}

TEST(EvalFilters, EveryRegisteredFilterRunsOnTheExcerpt) {
  marg_eval::Trial trial;
  std::string error;
  ASSERT_TRUE(marg_eval::load_trial(eval_test::excerpt_path(), trial, error)) << error;
  for (const auto& name : marg_eval::filter_names()) {
    const auto cfg = marg_eval::make_filter_config(name, error);
    ASSERT_NE(cfg, nullptr) << error;
    const auto est = marg_eval::run_filter(trial, *cfg);
    EXPECT_TRUE(est[0].allFinite()) << name << ": not initialised on the first sample";
    const auto s = marg_eval::score_estimates(trial, est);
    EXPECT_EQ(s.n_scored, trial.n_counted) << name;
    EXPECT_TRUE(std::isfinite(s.rms.total)) << name;
    // A sanity bound, not a quality claim; IMU-only filters have no heading reference, so
    // only their inclination is bounded.
    const bool imu = name.size() > 4 && name.compare(name.size() - 4, 4, "-imu") == 0;
    EXPECT_LT(imu ? s.rms.inclination : s.rms.total, 60.0) << name;
    EXPECT_GE(s.rms.total, s.rms.inclination) << name;
    // Every key prints back a value that --set takes again.
    auto again = marg_eval::make_filter_config(name, error);
    for (const auto& k : cfg->keys()) EXPECT_TRUE(again->set(k.key, k.value, error)) << name << ": " << error;
  }
}

}  // namespace
