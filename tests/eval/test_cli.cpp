// marg-eval's command line run in-process: modes, output formats, error exits, plots and
// the markdown formatter; and the parallel batch giving what a serial one gives.
#include <gtest/gtest.h>

#include <cstdlib>
#include <sstream>

#include "marg_eval/cli.hpp"
#include "marg_eval/evaluate.hpp"
#include "marg_eval/plot.hpp"
#include "marg_eval/report.hpp"
#include "util.hpp"

namespace {

using eval_test::TempDir;
using eval_test::write_text;

struct Run {
  int rc;
  std::string out, err;
};

Run run(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  const int rc = marg_eval::run_cli(args, out, err, false);
  return Run{rc, out.str(), err.str()};
}

std::size_t count_lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

TEST(EvalCli, TableOnTheExcerpt) {
  const auto r = run({"--filter", "agof,agof-paper", eval_test::excerpt_path()});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("broad_01_first70s"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("agof-paper"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("heading"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1 trial(s) x 2 filter(s)"), std::string::npos) << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;  // no progress bar when stderr is not a terminal
}

TEST(EvalCli, CsvRowsAndMeans) {
  const std::string x = eval_test::excerpt_path();
  const auto r = run({"--csv", "--filter", "gda-xio", "--filter", "fqa", x, x});
  ASSERT_EQ(r.rc, 0) << r.err;
  std::istringstream in(r.out);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "trial,filter,total_deg,heading_deg,inclination_deg,roll_deg,pitch_deg,yaw_deg");
  EXPECT_EQ(count_lines(r.out), 1u + 2 * 2 + 2);
  EXPECT_NE(r.out.find("\nbroad_01_first70s,gda-xio,"), std::string::npos);
  EXPECT_NE(r.out.find("\nmean,fqa,"), std::string::npos);
  // Mean of two copies of the same trial is that trial's value.
  std::getline(in, line);
  const std::string first_values = line.substr(line.find(",gda-xio,") + 9);
  EXPECT_NE(r.out.find("mean,gda-xio," + first_values), std::string::npos) << r.out;
}

TEST(EvalCli, SetIsAppliedAndShown) {
  const auto a = run({"--csv", "--filter", "gda-xio", eval_test::excerpt_path()});
  const auto b = run({"--csv", "--filter", "gda-xio", "--set", "beta=0.3", eval_test::excerpt_path()});
  ASSERT_EQ(a.rc, 0);
  ASSERT_EQ(b.rc, 0);
  EXPECT_NE(a.out, b.out);
  const auto t = run({"--filter=gda-xio", "--set=gda-xio:beta=0.3", eval_test::excerpt_path()});
  ASSERT_EQ(t.rc, 0) << t.err;
  EXPECT_NE(t.out.find("settings changed with --set: gda-xio:beta=0.3"), std::string::npos) << t.out;
  EXPECT_EQ(b.out, run({"--csv", "--filter", "gda-xio", "--set", "gda-xio:beta=0.3", eval_test::excerpt_path()}).out);
}

TEST(EvalCli, UsageErrorsExitTwo) {
  EXPECT_EQ(run({}).rc, 2);
  EXPECT_EQ(run({eval_test::excerpt_path()}).rc, 2);  // no filter
  EXPECT_EQ(run({"--filter", "agof"}).rc, 2);         // no recording
  const auto u = run({"--filter", "nope", eval_test::excerpt_path()});
  EXPECT_EQ(u.rc, 2);
  EXPECT_NE(u.err.find("unknown filter 'nope'"), std::string::npos) << u.err;
  const auto k = run({"--filter", "agof", "--set", "nope=1", eval_test::excerpt_path()});
  EXPECT_EQ(k.rc, 2);
  EXPECT_NE(k.err.find("valid keys:"), std::string::npos) << k.err;
  EXPECT_EQ(run({"--filter", "agof", "--jobs", "0", eval_test::excerpt_path()}).rc, 2);
  EXPECT_EQ(run({"--bogus"}).rc, 2);
  const auto h = run({"--help"});
  EXPECT_EQ(h.rc, 0);
  EXPECT_NE(h.out.find("usage:"), std::string::npos);
  const auto l = run({"--list"});
  EXPECT_EQ(l.rc, 0);
  EXPECT_NE(l.out.find("agof-paper:"), std::string::npos);
  EXPECT_NE(l.out.find("dip_gate_deg"), std::string::npos);
}

TEST(EvalCli, DataErrorsExitOne) {
  TempDir d;
  const auto notruth = write_text(d.file("notruth.csv"),
                                  "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n"
                                  "0,0,0,0,0,0,9.8,20,0,-40\n");
  const auto r = run({"--filter", "agof", notruth});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find(notruth + ": the recording has no truth columns"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
  // Every failing file is named, not only the first.
  const auto broken = write_text(d.file("broken.csv"), "t,gyr_x\n0,0\n");
  const auto two = run({"--filter", "fqa", notruth, broken, eval_test::excerpt_path()});
  EXPECT_EQ(two.rc, 1);
  EXPECT_NE(two.err.find("notruth.csv"), std::string::npos) << two.err;
  EXPECT_NE(two.err.find("broken.csv:1: header lacks"), std::string::npos) << two.err;
  EXPECT_EQ(run({"--filter", "agof", d.file("missing.csv")}).rc, 1);
  const auto empty_dir = run({"--filter", "agof", d.path() + "/"});
  EXPECT_EQ(empty_dir.rc, 1);  // two files in it, both bad
}

TEST(EvalCli, ParallelEqualsSerial) {
  const std::string x = eval_test::excerpt_path();
  const std::string filters = MARG_EVAL_SLOW_BUILD ? "gda-xio,fqa" : "all";
  const auto serial = run({"--csv", "--jobs", "1", "--filter", filters, x, x, x});
  const auto parallel = run({"--csv", "--jobs", "3", "--filter", filters, x, x, x});
  ASSERT_EQ(serial.rc, 0) << serial.err;
  EXPECT_EQ(serial.out, parallel.out);
}

TEST(EvalCli, ProgressBarOnlyWhenAsked) {
  const std::string x = eval_test::excerpt_path();
  std::ostringstream out, err;
  ASSERT_EQ(marg_eval::run_cli({"--filter", "fqa", x, x}, out, err, true), 0);
  EXPECT_NE(err.str().find("2/2"), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("\r"), std::string::npos);
  std::ostringstream out2, err2;
  ASSERT_EQ(marg_eval::run_cli({"--no-progress", "--filter", "fqa", x, x}, out2, err2, true), 0);
  EXPECT_TRUE(err2.str().empty());
  std::ostringstream out3, err3;  // one trial is not a long run
  ASSERT_EQ(marg_eval::run_cli({"--filter", "fqa", x}, out3, err3, true), 0);
  EXPECT_TRUE(err3.str().empty());
}

TEST(EvalCli, WriteEstimatesThenScoreThem) {
  TempDir d;
  const std::string x = eval_test::excerpt_path();
  const auto a = run({"--csv", "--filter", "gda-xio", "--write-estimates", d.path(), x});
  ASSERT_EQ(a.rc, 0) << a.err;
  const std::string est = d.file("broad_01_first70s.gda-xio.csv");
  const auto b = run({"--csv", "--estimate", est, "--recording", x, "--filter", "gda-xio"});
  ASSERT_EQ(b.rc, 0) << b.err;
  // estimate row and the filter row on one recording agree to the printed digits
  std::istringstream in(b.out);
  std::string header, est_row, filt_row;
  std::getline(in, header);
  std::getline(in, est_row);
  std::getline(in, filt_row);
  EXPECT_EQ(est_row.substr(est_row.find(',', est_row.find(',') + 1)),
            filt_row.substr(filt_row.find(',', filt_row.find(',') + 1)));
  EXPECT_NE(b.err.find("0 without an estimate"), std::string::npos) << b.err;
}

TEST(EvalCli, PlotWritesOnePngPerTrial) {
  std::string gp, error;
  if (!marg_eval::find_gnuplot(gp, error)) GTEST_SKIP() << error;
  TempDir d;
  const auto r = run({"--filter", "agof,gda-xio", "--plot", d.file("plots"), eval_test::excerpt_path()});
  ASSERT_EQ(r.rc, 0) << r.err;
  const std::string png = eval_test::read_text(d.file("plots/broad_01_first70s.png"));
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  EXPECT_LT(png.size(), 1000000u);
  // data and script are cleaned up after a good run
  EXPECT_TRUE(eval_test::read_text(d.file("plots/broad_01_first70s.dat")).empty());
}

TEST(EvalCli, PlotWithoutGnuplotSaysWhatToInstall) {
  ::setenv("MARG_GNUPLOT", "/nonexistent/gnuplot", 1);
  TempDir d;
  const auto r = run({"--filter", "agof", "--plot", d.path(), eval_test::excerpt_path()});
  ::unsetenv("MARG_GNUPLOT");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("MARG_GNUPLOT=/nonexistent/gnuplot is not an executable"), std::string::npos) << r.err;
  std::string gp, error;
  const char* old_path = std::getenv("PATH");
  const std::string saved = old_path ? old_path : "";
  ::setenv("PATH", d.path().c_str(), 1);
  EXPECT_FALSE(marg_eval::find_gnuplot(gp, error));
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_NE(error.find("gnuplot-nox"), std::string::npos) << error;
}

TEST(EvalCli, MarkdownFromResults) {
  TempDir d;
  const auto results = write_text(
      d.file("r.csv"),
      "trial,filter,total_deg,heading_deg,inclination_deg,roll_deg,pitch_deg,yaw_deg\n"
      "01_undisturbed_a,agof,2,1.5,1,1,1,1\n"
      "01_undisturbed_a,gda-xio,3,2,1,1,1,1\n"
      "30_disturbed_b,agof,4,3,2,1,1,1\n"
      "30_disturbed_b,gda-xio,5,4,3,1,1,1\n"

      "mean,agof,3,2.25,1.5,1,1,1\n");
  write_text(d.file("reference_madgwick_mahony.csv"),
             "trial,csv_available,madgwick9d_beta0.12_total_deg,madgwick9d_heading_deg,madgwick9d_inclination_deg,"
             "mahony9d_Kp0.74_Ki0.0012_total_deg,mahony9d_heading_deg,mahony9d_inclination_deg\n"
             "01_undisturbed_a,1,3.004,2,1,9,9,9\n30_disturbed_b,1,5,4.02,3,9,9,9\n");
  write_text(d.file("reference_vqf.csv"),
             "trial,vqf9d_default_total_deg,vqf9d_heading_deg,vqf9d_inclination_deg,vqf6d_inclination_deg\n"
             "01_undisturbed_a,1,1,0.5,0.5\n30_disturbed_b,1.5,1,1,1\n");
  const auto r = run({"--markdown", results, "--references", d.path()});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("| trial | `agof` | `gda-xio` | Madgwick (published) | VQF (published) |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| 01_undisturbed_a | 2.00 | 3.00 | 3.00 | **1.00** |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| **mean of 2** | 3.00 | 4.00 | 4.00 | **1.25** |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| `agof` | 2.00 | 4.00 | 3.00 |"), std::string::npos) << r.out;  // groups
  // per group against VQF, and trial by trial
  EXPECT_NE(r.out.find("Largest group gap of `agof` behind VQF: +2.50° (30_disturbed_b)."), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| `agof` | 1.75 | 0 of 2 | 0 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| `gda-xio` | 2.75 | 0 of 2 | 1 |"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("IMU only"), std::string::npos) << r.out;  // no agof-imu rows
  EXPECT_NE(r.out.find("**FAIL**: over 2 trials"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0.0200°"), std::string::npos) << r.out;  // 4.02 vs 4: the largest
  EXPECT_NE(r.out.find("- `agof`: AGOF"), std::string::npos) << r.out;
  // without gda-xio the check says why it is missing
  const auto r2 = write_text(d.file("r2.csv"),
                             "trial,filter,total_deg,heading_deg,inclination_deg,roll_deg,pitch_deg,yaw_deg\n"
                             "01_undisturbed_a,agof,2,1.5,1,1,1,1\n");
  const auto m2 = run({"--markdown", r2});
  ASSERT_EQ(m2.rc, 0) << m2.err;
  EXPECT_NE(m2.out.find("Not checked: `gda-xio` is not in these results"), std::string::npos) << m2.out;
  EXPECT_EQ(run({"--markdown", d.file("reference_vqf.csv")}).rc, 1);  // not marg-eval output
  // an AGOF filter's trials worse than VQF by more than 3° are named
  const auto r4 = write_text(d.file("r4.csv"),
                             "trial,filter,total_deg,heading_deg,inclination_deg,roll_deg,pitch_deg,yaw_deg\n"
                             "01_undisturbed_a,agof-paper,2,1.5,1,1,1,1\n30_disturbed_b,agof-paper,4.6,3,2,1,1,1\n");
  const auto m4 = run({"--markdown", r4, "--references", d.path()});
  ASSERT_EQ(m4.rc, 0) << m4.err;
  EXPECT_NE(m4.out.find("| `agof-paper` | 2.05 | 0 of 2 | 1: 30_disturbed_b (4.6 vs 1.5) |"), std::string::npos) << m4.out;
  // an IMU-only filter's inclination beside VQF 6D's
  const auto r3 = write_text(d.file("r3.csv"),
                             "trial,filter,total_deg,heading_deg,inclination_deg,roll_deg,pitch_deg,yaw_deg\n"
                             "01_undisturbed_a,agof-imu,9,9,0.75,1,1,1\n30_disturbed_b,agof-imu,9,9,0.45,1,1,1\n");
  const auto m3 = run({"--markdown", r3, "--references", d.path()});
  ASSERT_EQ(m3.rc, 0) << m3.err;
  EXPECT_NE(m3.out.find("| trial | `agof-imu` | VQF 6D (published) | VQF (published) |"), std::string::npos) << m3.out;
  EXPECT_NE(m3.out.find("| 01_undisturbed_a | 0.75 | **0.50** | **0.50** |"), std::string::npos) << m3.out;
  EXPECT_NE(m3.out.find("| **mean of 2** | **0.60** | 0.75 | 0.75 |"), std::string::npos) << m3.out;
}

TEST(EvalCli, Groups) {
  EXPECT_FALSE(marg_eval::is_disturbed("01_undisturbed_slow_rotation_A"));
  EXPECT_FALSE(marg_eval::is_disturbed("21_undisturbed_fast_combined"));
  EXPECT_TRUE(marg_eval::is_disturbed("24_disturbed_tapping_A"));
  EXPECT_TRUE(marg_eval::is_disturbed("34_disturbed_attached_magnet_3cm"));
  EXPECT_TRUE(marg_eval::is_disturbed("30_x"));
  EXPECT_FALSE(marg_eval::is_disturbed("broad_01_first70s"));
  EXPECT_TRUE(marg_eval::is_disturbed("Jakob_iPhone4S_Dist_BackPocket"));
  EXPECT_FALSE(marg_eval::is_disturbed("Thibaud_Nexus5_NoDist_AR"));
}

TEST(EvalCli, GroupsOfTheDatasets) {
  using marg_eval::group_of;
  // the 16 shared BROAD trials: 8 groups
  const std::vector<std::pair<const char*, const char*>> broad = {
      {"01_undisturbed_slow_rotation_A", "slow rotation"},
      {"02_undisturbed_slow_rotation_B", "slow rotation"},
      {"04_undisturbed_slow_rotation_with_breaks_A", "slow rotation"},
      {"06_undisturbed_fast_rotation_A", "fast rotation"},
      {"08_undisturbed_fast_rotation_with_breaks_A", "fast rotation"},
      {"10_undisturbed_slow_translation_A", "slow translation"},
      {"12_undisturbed_slow_translation_C", "slow translation"},
      {"15_undisturbed_fast_translation_A", "fast translation"},
      {"18_undisturbed_fast_translation_with_breaks_B", "fast translation"},
      {"21_undisturbed_fast_combined", "combined"},
      {"24_disturbed_tapping_A", "tapping and vibration"},
      {"26_disturbed_phone_vibration_A", "tapping and vibration"},
      {"28_disturbed_stationary_magnet_A", "stationary magnet"},
      {"30_disturbed_stationary_magnet_C", "stationary magnet"},
      {"32_disturbed_attached_magnet_1cm", "attached magnet"},
      {"34_disturbed_attached_magnet_3cm", "attached magnet"}};
  std::vector<std::string> names;
  for (const auto& [t, g] : broad) {
    EXPECT_EQ(group_of(t), g) << t;
    EXPECT_EQ(marg_eval::dataset_of(t), marg_eval::Dataset::Broad) << t;
    names.push_back(t);
  }
  const auto groups = marg_eval::group_trials(names);
  ASSERT_EQ(groups.size(), 8u);
  EXPECT_EQ(groups[0].name, "slow rotation");
  EXPECT_EQ(groups[0].trials.size(), 3u);
  EXPECT_EQ(groups[7].name, "attached magnet");
  EXPECT_EQ(group_of("Jakob_iPhone4S_Dist_BackPocket"), "back pocket");
  EXPECT_EQ(group_of("Jakob_iPhone4S_NoDist_Backpocket"), "back pocket");  // the dataset's spelling slip
  EXPECT_EQ(group_of("Thibaud_Nexus5_NoDist_RunningHand"), "running, hand");
  EXPECT_EQ(group_of("Guillaume_iPhone5_Dist_AR"), "AR");
  EXPECT_EQ(marg_eval::dataset_of("Guillaume_iPhone5_Dist_AR"), marg_eval::Dataset::Tyrex);
  EXPECT_EQ(marg_eval::dataset_of("broad_01_first70s"), marg_eval::Dataset::Other);
  EXPECT_EQ(group_of("broad_01_first70s"), "broad_01_first70s");  // its own group
}

}  // namespace
