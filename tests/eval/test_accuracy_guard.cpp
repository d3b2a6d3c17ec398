// Accuracy regression guard (issue 14): the product default, float core (`agof`) and fixed
// core (`agof-fixed`), on the 16 BROAD trials (MARG_BROAD_DIR; skipped with a message where
// absent) and on the 20 TYREX trials (MARG_TYREX_DIR; likewise). A change that makes the
// product default worse than the bound fails here, not in a doc nobody regenerated.
//
// The bounds are the means measured at the last re-tune (docs/agof-tuning.md,
// tools/tune-agof; docs/results.md, tools/results) plus 0.1°. Re-tuning the default moves
// them: set each to the new mean + 0.1°.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "marg_eval/evaluate.hpp"
#include "marg_eval/filters.hpp"

namespace {

constexpr double kMarginDeg = 0.1;
// Means at the last re-tune (the value that the bound adds kMarginDeg to).
constexpr double kBroadAgofMeanDeg = 2.525;
constexpr double kTyrexAgofMeanDeg = 11.958;
// The fixed-point core runs the same settings; its mean may differ from the float core's by
// rounding only (per trial: tests/fixed/test_agof_fixed_broad.cpp).
constexpr double kFixedVsFloatDeg = 0.01;

struct Means {
  double agof = NAN, fixed = NAN;
  std::size_t trials = 0;
};

Means run(const std::string& dir, std::size_t expected_trials) {
  Means m;
  std::vector<std::string> files, notes;
  std::string error;
  EXPECT_TRUE(marg_eval::expand_inputs({dir}, files, notes, error)) << error;
  EXPECT_EQ(files.size(), expected_trials) << dir;
  std::vector<std::unique_ptr<marg_eval::FilterConfig>> filters;
  EXPECT_TRUE(marg_eval::parse_filter_list("agof,agof-fixed", filters, error)) << error;
  marg_eval::BatchOptions opt;
  opt.files = files;
  for (const auto& f : filters) opt.filters.push_back(f.get());
  marg_eval::BatchResult r;
  EXPECT_TRUE(marg_eval::run_batch(opt, r, error)) << error;
  if (r.trials.empty()) return m;
  const auto mean = marg_eval::mean_over_trials(r, filters.size());
  m.agof = mean[0].total;
  m.fixed = mean[1].total;
  m.trials = r.trials.size();
  return m;
}

bool present(const std::string& file) { return ::access(file.c_str(), R_OK) == 0; }

void guard(const char* dataset, const std::string& dir, std::size_t n, double reference) {
  const Means m = run(dir, n);
  ASSERT_EQ(m.trials, n);
  const double bound = reference + kMarginDeg;
  std::printf("%s, %zu trials, mean total RMSE: agof %.3f deg, agof-fixed %.3f deg; bound %.3f deg "
              "(%.3f at the last re-tune + %.1f)\n",
              dataset, m.trials, m.agof, m.fixed, bound, reference, kMarginDeg);
  EXPECT_LE(m.agof, bound) << "the product default got worse on " << dataset;
  EXPECT_LE(m.fixed, bound) << "the fixed-point core's product default got worse on " << dataset;
  EXPECT_NEAR(m.fixed, m.agof, kFixedVsFloatDeg) << "fixed vs float core on " << dataset;
}

TEST(AccuracyGuard, ProductDefaultOnBroad) {
  const std::string dir = MARG_BROAD_DIR;
  if (!present(dir + "/01_undisturbed_slow_rotation_A.csv.gz"))
    GTEST_SKIP() << "BROAD data not found at " << dir << " (set MARG_BROAD_DIR)";
  if (MARG_EVAL_SLOW_BUILD) GTEST_SKIP() << "16 trials x 2 cores take minutes in a Debug/sanitizer build; the release build runs this guard";
  guard("BROAD", dir, 16, kBroadAgofMeanDeg);
}

TEST(AccuracyGuard, ProductDefaultOnTyrex) {
  const std::string dir = MARG_TYREX_DIR;
  if (!present(dir + "/Guillaume_Nexus5_NoDist_Texting.csv.gz"))
    GTEST_SKIP() << "TYREX data not found at " << dir << " (set MARG_TYREX_DIR)";
  if (MARG_EVAL_SLOW_BUILD) GTEST_SKIP() << "20 trials x 2 cores take minutes in a Debug/sanitizer build; the release build runs this guard";
  guard("TYREX", dir, 20, kTyrexAgofMeanDeg);
}

}  // namespace
