// The whole firmware in simulation on recordings: accuracy against the core replayed
// directly on the same recording, and the node's behaviour under injected faults.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <unordered_map>

#include "marg/agof.hpp"
#include "marg_host/metrics.hpp"
#include "rig.hpp"
#include "sim/icm20948_model.hpp"
#include "sim/lsm6dsox_model.hpp"

namespace {

const std::string kBundled = std::string(MARG_TEST_DATA_DIR) + "/broad_01_first70s.csv.gz";

const marg_host::Recording& bundled() {
  static marg_host::Recording rec;
  static bool loaded = false;
  if (!loaded) {
    marg_host::ReadError err;
    EXPECT_TRUE(marg_host::load_recording(kBundled, rec, err)) << err.str();
    loaded = true;
  }
  return rec;
}

/// BROAD total RMSE of the core replayed directly (as agof-replay does).
double direct_rmse(const marg_host::Recording& rec) {
  marg::Agof filter(marg::AgofSettings::product_default());
  marg_host::SampleConverter conv;
  marg_host::ErrorAccumulator acc;
  for (std::size_t i = 0; i < rec.rows.size(); ++i) {
    (void)filter.update(conv.convert(rec.rows[i]));
    if (!filter.initialised() || !marg_host::counts(rec, i)) continue;
    acc.add(marg_host::sample_error(filter.orientation().cast<double>(), marg_host::truth_nwu(rec, i)));
  }
  return acc.rms().total;
}

/// The same metric over the node's output lines, matched to rows by time stamp.
double node_rmse(const marg_host::Recording& rec, const sim::RunResult& res, std::size_t* matched = nullptr) {
  std::unordered_map<std::int64_t, std::size_t> by_t;
  for (std::size_t i = 0; i < rec.rows.size(); ++i) by_t[std::llround(rec.rows[i].t_s * 1e6)] = i;
  marg_host::ErrorAccumulator acc;
  std::size_t n = 0;
  for (const sim::OutRow& r : res.rows) {
    if (r.flags & app::nflag::kNotInitialised) continue;
    const auto it = by_t.find(r.t_us);
    if (it == by_t.end()) continue;
    ++n;
    if (!marg_host::counts(rec, it->second)) continue;
    const marg_host::Quatd q(r.q[0], r.q[1], r.q[2], r.q[3]);
    acc.add(marg_host::sample_error(q, marg_host::truth_nwu(rec, it->second)));
  }
  if (matched) *matched = n;
  return acc.rms().total;
}

sim::FaultSpec spec(const std::string& s) {
  sim::FaultSpec f;
  std::string err;
  EXPECT_TRUE(sim::parse_fault_spec(s, f, err)) << s << ": " << err;
  return f;
}

void expect_contiguous(const sim::RunResult& res) {
  for (std::size_t i = 0; i < res.rows.size(); ++i) ASSERT_EQ(res.rows[i].seq, i);
  EXPECT_EQ(res.parse_errors, 0u);
}

class FirmwareOnRecording : public ::testing::TestWithParam<const char*> {};

TEST_P(FirmwareOnRecording, MatchesDirectReplayWithinATenthOfADegree) {
  const auto& rec = bundled();
  ASSERT_FALSE(rec.rows.empty());
  sim::Rig rig(GetParam());
  sim::RunResult res;
  std::string err;
  ASSERT_TRUE(sim::run_recording(rig, rec, {}, app::NodeConfig{}, res, err)) << err;
  EXPECT_EQ(res.startup.imu_self_test, hal::Status::Ok);
  EXPECT_EQ(res.startup.mag_self_test, hal::Status::Ok);
  EXPECT_EQ(res.startup.calibration, hal::Status::NotFound);
  expect_contiguous(res);
  EXPECT_EQ(res.rows.size(), rec.rows.size());  // one line per recording row, none lost
  EXPECT_EQ(res.counters.drdy_timeouts, 0u);
  EXPECT_EQ(res.counters.drdy_dropped, 0u);
  EXPECT_EQ(res.counters.imu_read_errors + res.counters.mag_read_errors + res.bus_errors, 0u);
  EXPECT_EQ(res.counters.recoveries, 0u);
  EXPECT_GT(res.counters.config_checks, 100u);
  std::size_t matched = 0;
  const double node = node_rmse(rec, res, &matched);
  const double direct = direct_rmse(rec);
  EXPECT_EQ(matched, rec.rows.size());
  EXPECT_NEAR(node, direct, 0.1) << GetParam() << ": node " << node << " deg, direct " << direct << " deg";
  RecordProperty("node_rmse_deg", std::to_string(node));
  RecordProperty("direct_rmse_deg", std::to_string(direct));
  std::printf("[ %s ] BROAD total RMSE: node-sim %.4f deg, direct replay %.4f deg, diff %+.4f deg\n",
              GetParam(), node, direct, node - direct);
}

INSTANTIATE_TEST_SUITE_P(ChipSets, FirmwareOnRecording, ::testing::Values("lsm6dsox+lis3mdl", "icm20948"),
                         [](const auto& param_info) { return std::string(param_info.index == 0 ? "St" : "Tdk"); });

TEST(FirmwareOnBroad, AllTrialsMatchDirectReplay) {
  namespace fs = std::filesystem;
  const fs::path dir(MARG_BROAD_DIR);
  if (!fs::is_directory(dir)) GTEST_SKIP() << "BROAD data not found";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (std::isdigit(static_cast<unsigned char>(e.path().filename().string()[0])) &&
        e.path().string().find(".csv") != std::string::npos)
      files.push_back(e.path());  // the trials (NN_name.csv.gz), not the reference tables
  if (files.empty()) GTEST_SKIP() << "BROAD data not found";
  std::sort(files.begin(), files.end());
#if defined(__SANITIZE_ADDRESS__)
  files.resize(1);  // sanitizer builds run ~20x slower: one full trial checks the same path
#endif
  for (const auto& f : files) {
    marg_host::Recording rec;
    marg_host::ReadError rerr;
    ASSERT_TRUE(marg_host::load_recording(f.string(), rec, rerr)) << rerr.str();
    sim::Rig rig("lsm6dsox+lis3mdl");
    sim::RunResult res;
    std::string err;
    ASSERT_TRUE(sim::run_recording(rig, rec, {}, app::NodeConfig{}, res, err)) << err;
    EXPECT_EQ(res.rows.size(), rec.rows.size()) << rec.name;
    const double node = node_rmse(rec, res), direct = direct_rmse(rec);
    // Undisturbed trials: the firmware path equals direct replay within 0.1°. With a magnet
    // attached the magnetometer gates switch on and off every few samples, and LSB-level
    // differences (the chips' own quantisation) move individual gate decisions: 0.25°.
    const bool disturbed = rec.name.find("disturbed") != std::string::npos &&
                           rec.name.find("undisturbed") == std::string::npos;
    EXPECT_NEAR(node, direct, disturbed ? 0.25 : 0.1) << rec.name;
    std::printf("[ %s ] node-sim %.4f deg, direct %.4f deg, diff %+.4f\n", rec.name.c_str(), node, direct,
                node - direct);
  }
}

TEST(FirmwareFaults, MagnetometerNacksAreCountedAndSurvived) {
  const auto& rec = bundled();
  sim::Rig rig("lsm6dsox+lis3mdl");
  sim::RunResult res;
  std::string err;
  ASSERT_TRUE(sim::run_recording(rig, rec, {spec("lis3mdl:nack@reg=0x28,from=2.0s,count=10")},
                                 app::NodeConfig{}, res, err)) << err;
  EXPECT_EQ(res.fault_hits, 10u);
  EXPECT_EQ(res.counters.mag_read_errors, 10u);
  EXPECT_EQ(res.bus_errors, 10u);
  EXPECT_EQ(res.rows.size(), rec.rows.size());
  expect_contiguous(res);
  std::size_t flagged = 0;
  for (const auto& r : res.rows) flagged += (r.flags & app::nflag::kMagReadFailed) ? 1 : 0;
  EXPECT_EQ(flagged, 10u);
  EXPECT_NEAR(node_rmse(rec, res), direct_rmse(rec), 0.1);
}

TEST(FirmwareFaults, ImuResetIsFoundAndRecovered) {
  const auto& rec = bundled();
  sim::Rig rig("lsm6dsox+lis3mdl");
  sim::RunResult res;
  std::string err;
  ASSERT_TRUE(sim::run_recording(rig, rec, {spec("lsm6dsox:reset@from=5s")}, app::NodeConfig{}, res, err)) << err;
  EXPECT_EQ(res.fault_hits, 1u);
  EXPECT_GE(res.counters.drdy_timeouts, 1u);
  EXPECT_GE(res.counters.config_mismatches, 1u);
  EXPECT_EQ(res.counters.recoveries, 1u);
  EXPECT_EQ(res.counters.recovery_failures, 0u);
  // At most the samples of a few data-ready timeouts are lost, and none silently:
  const std::size_t lost = rec.rows.size() - res.rows.size();
  EXPECT_GT(lost, 0u);
  EXPECT_LT(lost, 40u);
  expect_contiguous(res);
  bool recovered_flag = false;
  for (const auto& r : res.rows) recovered_flag = recovered_flag || (r.flags & app::nflag::kRecovered);
  EXPECT_TRUE(recovered_flag);
  EXPECT_NEAR(node_rmse(rec, res), direct_rmse(rec), 0.5);
}

TEST(FirmwareFaults, MagnetometerResetIsRecovered) {
  const auto& rec = bundled();
  sim::Rig rig("lsm6dsox+lis3mdl");
  sim::RunResult res;
  std::string err;
  ASSERT_TRUE(sim::run_recording(rig, rec, {spec("lis3mdl:reset@from=10s")}, app::NodeConfig{}, res, err)) << err;
  EXPECT_EQ(res.counters.recoveries, 1u);
  EXPECT_GE(res.counters.config_mismatches, 1u);
  EXPECT_EQ(res.rows.size(), rec.rows.size());  // the IMU carried on; only the mag went stale
  EXPECT_NEAR(node_rmse(rec, res), direct_rmse(rec), 0.5);
}

TEST(FirmwareFaults, LostDataReadyIsPolledAndCounted) {
  const auto& rec = bundled();
  sim::Rig rig("lsm6dsox+lis3mdl");
  sim::RunResult res;
  std::string err;
  ASSERT_TRUE(sim::run_recording(rig, rec, {spec("lsm6dsox:nodrdy@from=3s,for=0.5s")}, app::NodeConfig{}, res, err)) << err;
  EXPECT_GE(res.counters.drdy_timeouts, 20u);
  std::size_t polled = 0;
  for (const auto& r : res.rows) polled += (r.flags & app::nflag::kDrdyTimeout) ? 1 : 0;
  EXPECT_EQ(polled, res.counters.drdy_timeouts);  // each timeout still delivered the latest sample
  EXPECT_LT(res.rows.size(), rec.rows.size());
  expect_contiguous(res);
}

TEST(FirmwareFaults, StuckImuIsReinitialised) {
  const auto& rec = bundled();
  sim::Rig rig("lsm6dsox+lis3mdl");
  sim::RunResult res;
  std::string err;
  ASSERT_TRUE(sim::run_recording(rig, rec, {spec("lsm6dsox:stuck@from=3s,for=2s")}, app::NodeConfig{}, res, err)) << err;
  EXPECT_GE(res.counters.stuck, 1u);
  EXPECT_GE(res.counters.recoveries, 1u);
}

TEST(FirmwareFaults, TdkMagnetometerTimeoutsAndIcmReset) {
  const auto& rec = bundled();
  sim::Rig rig("icm20948");
  sim::RunResult res;
  std::string err;
  ASSERT_TRUE(sim::run_recording(rig, rec,
                                 {spec("ak09916:timeout@from=1s,count=5"), spec("icm20948:reset@from=20s")},
                                 app::NodeConfig{}, res, err)) << err;
  // 5 failed transfers: 3 sample reads, then (3 in a row) the check and the re-init probe.
  EXPECT_EQ(rig.model("ak09916")->faults().total_hits(), 5u);
  EXPECT_EQ(res.counters.mag_read_errors, 3u);
  EXPECT_GE(res.counters.recoveries, 2u);  // the magnetometer, then the ICM-20948 after its reset
  expect_contiguous(res);
  EXPECT_NEAR(node_rmse(rec, res), direct_rmse(rec), 0.5);
}

TEST(FirmwareFaults, WrongIdentityStopsStartUp) {
  const auto& rec = bundled();
  sim::Rig rig("lsm6dsox+lis3mdl");
  sim::RunResult res;
  std::string err;
  EXPECT_FALSE(sim::run_recording(rig, rec, {spec("lsm6dsox:wrongid@value=0x6a")}, app::NodeConfig{}, res, err));
  EXPECT_EQ(res.startup.imu_init, hal::Status::WrongId);
  EXPECT_NE(err.find("wrong-id"), std::string::npos) << err;
}

TEST(FirmwareFaults, UnknownFaultDeviceIsAnError) {
  sim::Rig rig("icm20948");
  sim::RunResult res;
  std::string err;
  EXPECT_FALSE(sim::run_recording(rig, bundled(), {spec("lis3mdl:nack")}, app::NodeConfig{}, res, err));
  EXPECT_NE(err.find("lis3mdl"), std::string::npos);
}

TEST(FirmwareFaults, AbsentMagnetometerRunsImuOnly) {
  // Without a magnetometer the product default initialises from gyro and accelerometer
  // after imu_after_s and flags every update IMU-only (heading gyro-only).
  const auto& rec = bundled();
  sim::Rig rig("lsm6dsox+lis3mdl");
  sim::RunResult res;
  std::string err;
  ASSERT_TRUE(sim::run_recording(rig, rec, {spec("lis3mdl:nack")}, app::NodeConfig{}, res, err)) << err;
  EXPECT_NE(res.startup.mag_init, hal::Status::Ok);
  ASSERT_EQ(res.rows.size(), rec.rows.size());
  ASSERT_TRUE(res.rows.front().flags & app::nflag::kNotInitialised);
  bool initialised = false;
  for (const auto& r : res.rows) {
    ASSERT_TRUE(r.flags & app::nflag::kMagAbsent);
    if (!(r.flags & app::nflag::kNotInitialised)) initialised = true;
    if (initialised) {
      ASSERT_FALSE(r.flags & app::nflag::kNotInitialised);
      ASSERT_TRUE(r.flags & marg::flag::kImuOnly);
    }
  }
  EXPECT_TRUE(initialised);
}

TEST(FirmwareStartup, SelfTestFailureAndCalibrationAreReported) {
  const auto& rec = bundled();
  sim::Rig rig("lsm6dsox+lis3mdl");
  dynamic_cast<sim::Lsm6dsoxModel*>(rig.model("lsm6dsox"))->set_self_test_scale(0.0);
  app::Calibration cal;
  ASSERT_EQ(app::store_calibration(rig.storage, cal), hal::Status::Ok);
  sim::RunResult res;
  std::string err;
  ASSERT_TRUE(sim::run_recording(rig, rec, {}, app::NodeConfig{}, res, err)) << err;
  EXPECT_EQ(res.startup.imu_self_test, hal::Status::SelfTestFailed);
  EXPECT_EQ(res.startup.calibration, hal::Status::Ok);
  for (const auto& r : res.rows) {
    ASSERT_TRUE(r.flags & app::nflag::kSelfTestFailed);
    ASSERT_FALSE(r.flags & app::nflag::kUncalibrated);
  }
  // Identity calibration from storage: still the same result as direct replay.
  EXPECT_NEAR(node_rmse(rec, res), direct_rmse(rec), 0.1);
}

TEST(FirmwareStartup, StoredGyroBiasIsRemoved) {
  // A recording with a constant gyro offset, and the same offset stored as calibration:
  // the node must match direct replay of the offset-free recording.
  marg_host::Recording biased = bundled();
  const marg_host::Vec3d b(0.02, -0.01, 0.015);
  for (auto& r : biased.rows) r.gyr += b;
  sim::Rig rig("lsm6dsox+lis3mdl");
  app::Calibration cal;
  cal.gyro_bias_rad_s[0] = 0.02f;
  cal.gyro_bias_rad_s[1] = -0.01f;
  cal.gyro_bias_rad_s[2] = 0.015f;
  ASSERT_EQ(app::store_calibration(rig.storage, cal), hal::Status::Ok);
  sim::RunResult res;
  std::string err;
  ASSERT_TRUE(sim::run_recording(rig, biased, {}, app::NodeConfig{}, res, err)) << err;
  EXPECT_NEAR(node_rmse(biased, res), direct_rmse(bundled()), 0.1);
}

}  // namespace
