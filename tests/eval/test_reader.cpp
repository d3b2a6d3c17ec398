// The recording reader on malformed files (each written here into a temp folder): every
// problem is an error naming the file and the right line, never a crash; and reading real
// files, the bundled 20,000-row excerpt and a whole BROAD trial (~57,000 rows).
#include <gtest/gtest.h>
#include <zlib.h>

#include <string>

#include "marg_eval/evaluate.hpp"
#include "marg_host/recording.hpp"
#include "marg_host/text.hpp"
#include "util.hpp"

namespace {

using eval_test::TempDir;
using eval_test::write_text;

const char* kHeader = "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z,quat_w,quat_x,quat_y,quat_z,movement\n";

std::string row(double t) {
  return std::to_string(t) + ",0.01,0.02,0.03,0.1,0.2,9.8,20,1,-40,1,0,0,0,1\n";
}

// Loads `path` and expects a failure at `line` whose message names the file.
void expect_error(const std::string& path, std::size_t line, const std::string& what) {
  marg_host::Recording rec;
  marg_host::ReadError err;
  ASSERT_FALSE(marg_host::load_recording(path, rec, err)) << path;
  EXPECT_EQ(err.file, path);
  EXPECT_EQ(err.line, line) << err.str();
  const std::string s = err.str();
  EXPECT_NE(s.find(path + ":" + std::to_string(line) + ":"), std::string::npos) << s;
  EXPECT_NE(s.find(what), std::string::npos) << s;
  // marg-eval reports the same message.
  marg_eval::Trial trial;
  std::string e2;
  EXPECT_FALSE(marg_eval::load_trial(path, trial, e2));
  EXPECT_EQ(e2, s);
}

TEST(EvalReader, WrongColumnCount) {
  TempDir d;
  const auto p = write_text(d.file("cols.csv"), std::string(kHeader) + row(0.0) + "0.01,1,2,3\n" + row(0.02));
  expect_error(p, 3, "expected 15 columns, found 4");
}

TEST(EvalReader, TooManyColumns) {
  TempDir d;
  std::string r = row(0.01);
  r.insert(r.size() - 1, ",7");
  const auto p = write_text(d.file("many.csv"), std::string(kHeader) + row(0.0) + r);
  expect_error(p, 3, "too many columns");
}

TEST(EvalReader, TextInANumber) {
  TempDir d;
  const auto p = write_text(d.file("text.csv"), std::string(kHeader) + row(0.0) + row(0.01) +
                                                   "0.02,0.01,abc,0.03,0.1,0.2,9.8,20,1,-40,1,0,0,0,1\n");
  expect_error(p, 4, "column 3: not a number: 'abc'");
}

// A NUL byte inside a line (binary data) and a zero-filled tail (what a power loss can leave
// behind a file's last complete line) are refused at their line, not read short or taken for
// the end of the file (found by tests/fuzz, corpus/recording/regress-nul-in-header).
TEST(EvalReader, NulByteInALine) {
  TempDir d;
  std::string r = row(0.01);
  r[3] = '\0';
  const auto p = write_text(d.file("nul.csv"), std::string(kHeader) + row(0.0) + r + row(0.02));
  expect_error(p, 3, "NUL byte");
  const auto z = write_text(d.file("zeros.csv"), std::string(kHeader) + row(0.0) + row(0.01) +
                                                    std::string(300, '\0'));
  expect_error(z, 4, "NUL byte");
}

TEST(EvalReader, TimeGoingBack) {
  TempDir d;
  const auto p = write_text(d.file("time.csv"), std::string(kHeader) + row(0.0) + row(0.01) + row(0.02) + row(0.015));
  expect_error(p, 5, "time does not increase");
}

TEST(EvalReader, RepeatedTimeStamp) {
  TempDir d;
  const auto p = write_text(d.file("same.csv"), std::string(kHeader) + row(0.0) + row(0.0));
  expect_error(p, 3, "time does not increase");
}

TEST(EvalReader, MissingHeaderColumn) {
  TempDir d;
  const auto p = write_text(d.file("header.csv"),
                            "t,gyr_x,gyr_y,gyr_z,acc_x,acc_z,mag_x,mag_y,mag_z\n0,1,2,3,4,5,6,7,8\n");
  expect_error(p, 1, "header lacks required column(s): acc_y");
}

TEST(EvalReader, LineNumbersCountCommentLines) {
  TempDir d;
  const auto p = write_text(d.file("comment.csv"),
                            std::string("# truth_frame: ENU\n# a note\n") + kHeader + row(0.0) + "x\n");
  expect_error(p, 5, "not a number");
}

TEST(EvalReader, EmptyAndMissingFiles) {
  TempDir d;
  marg_host::Recording rec;
  marg_host::ReadError err;
  const auto empty = write_text(d.file("empty.csv"), "");
  EXPECT_FALSE(marg_host::load_recording(empty, rec, err));
  EXPECT_NE(err.str().find(empty), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("empty file"), std::string::npos) << err.str();
  const std::string missing = d.file("nope.csv.gz");
  EXPECT_FALSE(marg_host::load_recording(missing, rec, err));
  EXPECT_NE(err.str().find(missing), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("cannot open"), std::string::npos) << err.str();
}

TEST(EvalReader, HeaderOnlyHasNoRows) {
  TempDir d;
  marg_host::Recording rec;
  marg_host::ReadError err;
  const auto p = write_text(d.file("head.csv"), kHeader);
  EXPECT_FALSE(marg_host::load_recording(p, rec, err));
  EXPECT_NE(err.str().find("no data rows"), std::string::npos) << err.str();
}

// Counts the complete lines zlib can give back from a damaged gzip file before it fails.
std::size_t complete_lines_before_error(const std::string& path) {
  gzFile gz = gzopen(path.c_str(), "rb");
  std::size_t newlines = 0;
  char buf[8192];
  for (;;) {
    const int n = gzread(gz, buf, sizeof buf);
    if (n <= 0) break;
    for (int i = 0; i < n; ++i) newlines += buf[i] == '\n';
  }
  gzclose(gz);
  return newlines;
}

TEST(EvalReader, TruncatedGzip) {
  TempDir d;
  const std::string whole = eval_test::read_text(eval_test::excerpt_path());
  ASSERT_GT(whole.size(), 1000u);
  const auto p = write_text(d.file("half.csv.gz"), whole.substr(0, whole.size() / 2));
  const std::size_t complete = complete_lines_before_error(p);
  ASSERT_GT(complete, 100u);
  // The first line that is not complete is where it fails (a partial last row is not taken).
  expect_error(p, complete + 1, "truncated or corrupt gzip");
}

TEST(EvalReader, CorruptGzipBody) {
  TempDir d;
  std::string whole = eval_test::read_text(eval_test::excerpt_path());
  for (std::size_t i = whole.size() / 3; i < whole.size() / 3 + 64; ++i) whole[i] = static_cast<char>(whole[i] ^ 0x5a);
  const auto p = write_text(d.file("bad.csv.gz"), whole);
  marg_host::Recording rec;
  marg_host::ReadError err;
  EXPECT_FALSE(marg_host::load_recording(p, rec, err));
  EXPECT_NE(err.str().find(p + ":"), std::string::npos) << err.str();
  EXPECT_GT(err.line, 1u) << err.str();
}

TEST(EvalReader, NoTruthIsReportedClearly) {
  TempDir d;
  const auto p = write_text(d.file("notruth.csv"),
                            "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n"
                            "0,0,0,0,0,0,9.8,20,0,-40\n0.01,0,0,0,0,0,9.8,20,0,-40\n");
  marg_eval::Trial trial;
  std::string error;
  EXPECT_FALSE(marg_eval::load_trial(p, trial, error));
  EXPECT_NE(error.find(p), std::string::npos) << error;
  EXPECT_NE(error.find("no truth"), std::string::npos) << error;
}

TEST(EvalReader, NothingCountsIsReportedClearly) {
  TempDir d;
  const auto p = write_text(d.file("still.csv"), std::string(kHeader) +
                                                    "0,0,0,0,0,0,9.8,20,0,-40,1,0,0,0,0\n"
                                                    "0.01,0,0,0,0,0,9.8,20,0,-40,nan,nan,nan,nan,1\n");
  marg_eval::Trial trial;
  std::string error;
  EXPECT_FALSE(marg_eval::load_trial(p, trial, error));
  EXPECT_NE(error.find("no sample counts"), std::string::npos) << error;
}

TEST(EvalReader, BundledExcerpt) {
  marg_host::Recording rec;
  marg_host::ReadError err;
  ASSERT_TRUE(marg_host::load_recording(eval_test::excerpt_path(), rec, err)) << err.str();
  EXPECT_EQ(rec.rows.size(), 20000u);
  EXPECT_EQ(rec.name, "broad_01_first70s");
  EXPECT_TRUE(rec.has_truth);
  EXPECT_TRUE(rec.has_movement);
  EXPECT_EQ(rec.truth_frame, marg_host::TruthFrame::ENU);
  EXPECT_DOUBLE_EQ(rec.rows[0].t_s, 0.0);
  EXPECT_DOUBLE_EQ(rec.rows[0].gyr[0], -0.00106465);
  EXPECT_DOUBLE_EQ(rec.rows[0].mag[2], -38.3379);
  EXPECT_DOUBLE_EQ(rec.rows[0].truth[0], 0.999733);
  EXPECT_FALSE(rec.rows[0].movement);
  EXPECT_NEAR(rec.rows.back().t_s, 19999 * 0.0035, 1e-9);
}

TEST(EvalReader, WholeBroadTrial) {
  const std::string p = eval_test::broad_trial("01_undisturbed_slow_rotation_A");
  if (::access(p.c_str(), R_OK) != 0) GTEST_SKIP() << "BROAD data not found at " << eval_test::broad_dir();
  marg_eval::Trial trial;
  std::string error;
  ASSERT_TRUE(marg_eval::load_trial(p, trial, error)) << error;
  EXPECT_EQ(trial.rec.rows.size(), 56940u);  // 56,941 lines with the header
  EXPECT_EQ(trial.samples.size(), trial.rec.rows.size());
  EXPECT_NEAR(trial.period_s, 0.0035, 1e-9);
  EXPECT_GT(trial.n_counted, 30000u);
  EXPECT_LT(trial.n_counted, trial.rec.rows.size());
}

TEST(EvalReader, FolderListsRecordingsSortedAndLeavesOthersOut) {
  TempDir d;
  write_text(d.file("b.csv"), std::string(kHeader) + row(0));
  write_text(d.file("a.csv"), std::string(kHeader) + row(0));
  write_text(d.file("reference_x.csv"), "trial,total_deg\n01,2.0\n");
  write_text(d.file("notes.txt"), "x");
  std::vector<std::string> files, notes;
  std::string error;
  ASSERT_TRUE(marg_eval::expand_inputs({d.path()}, files, notes, error)) << error;
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(files[0], d.file("a.csv"));
  EXPECT_EQ(files[1], d.file("b.csv"));
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find(d.path() + ": left out, not recordings"), std::string::npos) << notes[0];
  EXPECT_NE(notes[0].find(" reference_x.csv"), std::string::npos) << notes[0];
  // A file named directly is kept (and fails on loading, with its message).
  files.clear();
  ASSERT_TRUE(marg_eval::expand_inputs({d.file("reference_x.csv")}, files, notes, error));
  EXPECT_EQ(files.size(), 1u);
  EXPECT_FALSE(marg_eval::expand_inputs({d.file("missing.csv")}, files, notes, error));
  EXPECT_NE(error.find("no such file"), std::string::npos) << error;
}

// The field splitter of the .sto and joint-angle readers: empty fields kept, '\r' dropped.
TEST(SplitFields, KeepsEmptyFieldsAndDropsCarriageReturns) {
  using V = std::vector<std::string>;
  EXPECT_EQ(marg_host::split_fields("", ','), V{""});
  EXPECT_EQ(marg_host::split_fields("a,,b", ','), (V{"a", "", "b"}));
  EXPECT_EQ(marg_host::split_fields("a,b,", ','), (V{"a", "b", ""}));
  EXPECT_EQ(marg_host::split_fields("t\tx,y\r", '\t'), (V{"t", "x,y"}));
  EXPECT_EQ(marg_host::split_fields("1\r\n2", ','), V{"1\n2"});
}

}  // namespace
