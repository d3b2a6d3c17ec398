// KF (multiplicative EKF): convergence on exact synthetic data, bias estimation, heading-only
// magnetometer update, covariance kept symmetric positive.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cstdio>
#include <string>

#include "baseline_synthetic.hpp"
#include "marg/kf.hpp"

namespace {

using synth::kDeg;

TEST(Kf, LevelNorthIsIdentity) {
  marg::Kf f;
  ASSERT_EQ(f.update(synth::static_sample(marg::quat_identity<double>(), 0)),
            marg::UpdateStatus::Initialised);
  for (int k = 1; k <= 200; ++k)
    ASSERT_EQ(f.update(synth::static_sample(marg::quat_identity<double>(), k * 10000)),
              marg::UpdateStatus::Ok);
  EXPECT_LT(synth::angle_deg(f.orientation(), marg::quat_identity<double>()), 1e-3);
}

// Exact data: the data-sheet preset (whose noise model is closest to the truth) and the
// default (effective noise, slower) both converge from a start 90° off.
struct WrongStartCase {
  const char* name;
  marg::KfSettings settings;
  double duration_s, from_s, rms_bound_deg, max_bound_deg;
};
// ctest shows a parameter through PrintTo (otherwise as raw bytes).
void PrintTo(const WrongStartCase& c, std::ostream* os) { *os << c.name; }

class KfWrongStart : public ::testing::TestWithParam<WrongStartCase> {};

TEST_P(KfWrongStart, ConvergesOnMotion) {
  const WrongStartCase& c = GetParam();
  synth::Options o;
  o.duration_s = c.duration_s;
  const synth::Data d = synth::make(o);
  marg::Kf f(c.settings);
  // First sample claims the sensor is 90° away (yaw 70°, pitch −40°, roll 50° off).
  const synth::Quatd wrong = marg::quat_mul<double>(
      d.truth[0], marg::quat_from_euler_zyx<double>(50 * kDeg, -40 * kDeg, 70 * kDeg));
  ASSERT_EQ(f.update(synth::static_sample(wrong, d.samples[0].t_us - 10000)),
            marg::UpdateStatus::Initialised);
  EXPECT_GT(synth::angle_deg(f.orientation(), d.truth[0]), 60.0);
  const synth::RunResult r = synth::run(f, d, c.from_s, o.rate_hz);
  EXPECT_EQ(r.not_advanced, 0u);
  EXPECT_LT(r.rms_deg, c.rms_bound_deg);
  EXPECT_LT(r.max_deg, c.max_bound_deg);
  std::printf("  %s: RMS %.3f°, max %.3f° after %.0f s\n", c.name, r.rms_deg, r.max_deg, c.from_s);
}

INSTANTIATE_TEST_SUITE_P(
    Presets, KfWrongStart,
    ::testing::Values(WrongStartCase{"datasheet", marg::KfSettings::datasheet(), 60.0, 20.0, 0.1, 0.3},
                      WrongStartCase{"typical_mems", marg::KfSettings::typical_mems(), 180.0, 90.0, 0.3, 0.5}),
    [](const ::testing::TestParamInfo<WrongStartCase>& i) { return std::string(i.param.name); });

TEST(Kf, EstimatesGyroBiasWithNoise) {
  synth::Options o;
  o.duration_s = 120.0;
  o.gyro_bias = synth::Vec3d(0.02, -0.015, 0.01);
  o.gyro_noise = 0.002;  // rad/s per sample at 100 Hz (0.2 mrad/s/√Hz... ×10: a noisy part)
  o.acc_noise = 0.05;
  o.mag_noise = 0.5;
  const synth::Data d = synth::make(o);
  marg::Kf f;
  const synth::RunResult r = synth::run(f, d, 30.0, o.rate_hz);
  EXPECT_LT(r.rms_deg, 1.0);
  EXPECT_LT(r.max_deg, 3.0);
  const marg::Vec3 err = f.gyro_bias() - o.gyro_bias.cast<float>();
  EXPECT_LT(err.norm(), 2e-3f) << f.gyro_bias().transpose();
}

TEST(Kf, RestWithBiasedGyroStaysPut) {
  synth::Options o;
  o.motion = 0.0;
  o.duration_s = 60.0;
  o.gyro_bias = synth::Vec3d(0.01, 0.01, -0.02);
  const synth::Data d = synth::make(o);
  marg::Kf f(marg::KfSettings::datasheet());
  const synth::RunResult r = synth::run(f, d, 0.0, o.rate_hz);
  EXPECT_LT(r.max_deg, 0.5);
  EXPECT_LT((f.gyro_bias() - o.gyro_bias.cast<float>()).norm(), 1e-3f);
}

TEST(Kf, MagnetometerUpdateNeverTilts) {
  // Motion first, so P has cross terms between heading and tilt (right after initialisation
  // it is isotropic and any gain would be vertical anyway).
  synth::Options o;
  o.duration_s = 10.0;
  const synth::Data d = synth::make(o);
  marg::Kf f;
  for (const marg::MargSample& s : d.samples) ASSERT_TRUE(marg::advanced(f.update(s)));
  const synth::Quatd q_end = d.truth.back();
  const marg::Vec3 up0 = marg::rotate_to_sensor<float>(f.orientation(), marg::Vec3(0, 0, 1));
  // No accelerometer (zero vector), a field that says the heading is 30° off AND is tilted:
  // only the heading may move. The gyro reads the current bias estimate, so the prediction
  // does not rotate and every change comes from the magnetometer updates.
  marg::MargSample s = synth::static_sample(
      marg::quat_mul<double>(q_end, marg::quat_from_euler_zyx<double>(10 * kDeg, 5 * kDeg, 30 * kDeg)),
      0);
  s.acc = marg::Vec3::Zero();
  for (int k = 1; k <= 500; ++k) {
    s.t_us = d.samples.back().t_us + k * 10000;
    s.gyr = f.gyro_bias();
    ASSERT_EQ(f.update(s), marg::UpdateStatus::Ok);
  }
  const marg::Vec3 up1 = marg::rotate_to_sensor<float>(f.orientation(), marg::Vec3(0, 0, 1));
  EXPECT_LT((up1 - up0).norm(), 1e-5f);
  EXPECT_GT(synth::angle_deg(f.orientation(), q_end), 5.0);  // but the heading did move
}

TEST(Kf, CovarianceStaysSymmetricPositive) {
  synth::Options o;
  o.duration_s = 30.0;
  o.gyro_noise = 0.002;
  o.acc_noise = 0.05;
  o.mag_noise = 0.5;
  const synth::Data d = synth::make(o);
  marg::Kf f;
  for (std::size_t k = 0; k < d.samples.size(); ++k) {
    ASSERT_TRUE(marg::advanced(f.update(d.samples[k])));
    if (k % 100 != 0) continue;
    const marg::Kf::Mat6& p = f.covariance();
    ASSERT_TRUE(p.allFinite());
    ASSERT_LT((p - p.transpose()).cwiseAbs().maxCoeff(), 1e-12f) << "k=" << k;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(p.cast<double>());
    ASSERT_GT(es.eigenvalues().minCoeff(), 0.0) << "k=" << k;
  }
}

}  // namespace
