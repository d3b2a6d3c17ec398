// Bad inputs have the outcomes Agof::update defines, for each baseline, and the state never
// becomes NaN: NaN/Inf/zero vectors, Δt ≤ 0, Δt > max_dt, non-finite gyro, vertical field.
#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <type_traits>
#include <utility>

#include "baseline_synthetic.hpp"
#include "marg/agof.hpp"
#include "marg/fqa.hpp"
#include "marg/gda.hpp"
#include "marg/kf.hpp"

namespace {

using marg::UpdateStatus;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

marg::MargSample level(std::int64_t t_us) {
  marg::MargSample s = synth::static_sample(marg::quat_identity<double>(), t_us);
  s.gyr = marg::Vec3(0.01f, 0.0f, 0.0f);
  return s;
}

template <class F>
void expect_sane(const F& f) {
  ASSERT_TRUE(f.orientation().allFinite());
  EXPECT_NEAR(f.orientation().norm(), 1.0f, 1e-5f);
}

template <class F>
class BaselineBadInput : public ::testing::Test {
 protected:
  F f;
};

using Filters = ::testing::Types<marg::Gda, marg::Fqa, marg::Kf>;
TYPED_TEST_SUITE(BaselineBadInput, Filters);

TYPED_TEST(BaselineBadInput, WaitsForAValidPair) {
  marg::MargSample s = level(0);
  s.acc = marg::Vec3(kNaN, 0, 9.81f);
  EXPECT_EQ(this->f.update(s), UpdateStatus::WaitingForInit);
  s = level(10000);
  s.mag = marg::Vec3::Zero();
  EXPECT_EQ(this->f.update(s), UpdateStatus::WaitingForInit);
  s = level(20000);
  s.mag = marg::Vec3(0, 0, -40);  // parallel to gravity: heading undefined
  EXPECT_EQ(this->f.update(s), UpdateStatus::WaitingForInit);
  EXPECT_FALSE(this->f.initialised());
  EXPECT_EQ(this->f.update(level(30000)), UpdateStatus::Initialised);
  EXPECT_TRUE(this->f.initialised());
  expect_sane(this->f);
}

TYPED_TEST(BaselineBadInput, BadTimeReAnchors) {
  ASSERT_EQ(this->f.update(level(1000000)), UpdateStatus::Initialised);
  ASSERT_EQ(this->f.update(level(1010000)), UpdateStatus::Ok);
  EXPECT_EQ(this->f.update(level(1010000)), UpdateStatus::BadTime);  // Δt = 0
  EXPECT_EQ(this->f.update(level(1000000)), UpdateStatus::BadTime);  // backwards
  EXPECT_EQ(this->f.update(level(1010000)), UpdateStatus::Ok);       // re-anchored at 1.000 s
  EXPECT_EQ(this->f.update(level(5000000)), UpdateStatus::BadTime);  // gap > max_dt
  EXPECT_EQ(this->f.update(level(5010000)), UpdateStatus::Ok);       // one sample lost only
  expect_sane(this->f);
}

TYPED_TEST(BaselineBadInput, GarbageNeverReachesTheState) {
  ASSERT_EQ(this->f.update(level(0)), UpdateStatus::Initialised);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pick(0, 9);
  const float specials[] = {kNaN, kInf, -kInf, 0.0f, 1e30f, -1e30f, 1e-30f, 9.81f, -40.0f, 3.0f};
  std::int64_t t = 0;
  for (int k = 0; k < 5000; ++k) {
    t += (k % 97 == 0) ? 0 : 10000;
    marg::MargSample s = level(t);
    for (int i = 0; i < 3; ++i) {
      if (pick(rng) < 3) s.gyr[i] = specials[pick(rng)];
      if (pick(rng) < 3) s.acc[i] = specials[pick(rng)];
      if (pick(rng) < 3) s.mag[i] = specials[pick(rng)];
    }
    s.mag_fresh = pick(rng) < 7;
    (void)this->f.update(s);
    ASSERT_TRUE(this->f.orientation().allFinite()) << "k=" << k;
    ASSERT_NEAR(this->f.orientation().norm(), 1.0f, 1e-4f) << "k=" << k;
  }
  // And it still works afterwards on clean data (5 min: GDA's ζ unlearns a clamped bias
  // slowly).
  for (int k = 0; k < 30000; ++k) {
    t += 10000;
    marg::MargSample s = level(t);
    s.gyr = marg::Vec3::Zero();
    ASSERT_TRUE(marg::advanced(this->f.update(s)));
  }
  EXPECT_LT(synth::angle_deg(this->f.orientation(), marg::quat_identity<double>()), 5.0);
}

// GDA and KF use the gyro; a non-finite one skips the sample and keeps the clock anchor.
template <class F>
void check_bad_gyro(F& f) {
  ASSERT_EQ(f.update(level(0)), UpdateStatus::Initialised);
  marg::MargSample s = level(10000);
  s.gyr = marg::Vec3(kNaN, 0, 0);
  EXPECT_EQ(f.update(s), UpdateStatus::BadGyro);
  s.gyr = marg::Vec3(0, kInf, 0);
  s.t_us = 20000;
  EXPECT_EQ(f.update(s), UpdateStatus::BadGyro);
  EXPECT_EQ(f.update(level(30000)), UpdateStatus::Ok);  // Δt = 30 ms across the gap
  expect_sane(f);
}

TEST(BaselineBadGyro, Gda) {
  marg::Gda f;
  check_bad_gyro(f);
  EXPECT_TRUE(f.gyro_bias().allFinite());
}

TEST(BaselineBadGyro, Kf) {
  marg::Kf f;
  check_bad_gyro(f);
  EXPECT_TRUE(f.gyro_bias().allFinite());
  EXPECT_TRUE(f.covariance().allFinite());
}

TEST(BaselineBadGyro, FqaIgnoresTheGyro) {
  marg::Fqa f;
  ASSERT_EQ(f.update(level(0)), UpdateStatus::Initialised);
  marg::MargSample s = level(10000);
  s.gyr = marg::Vec3(kNaN, kInf, 0);
  EXPECT_EQ(f.update(s), UpdateStatus::Ok);
  expect_sane(f);
}

// Without the accelerometer GDA integrates the gyro only; without the magnetometer it runs
// x-io's IMU form (gravity only), and the heading then follows the gyro.
TEST(BaselineBadSensor, GdaFallsBackLikeXio) {
  marg::GdaSettings st = marg::GdaSettings::xio();
  st.init = marg::GdaInit::Triad;
  marg::Gda f(st);
  ASSERT_EQ(f.update(level(0)), UpdateStatus::Initialised);
  const marg::Quat q0 = f.orientation();
  marg::MargSample s = level(10000);
  s.acc = marg::Vec3::Zero();
  s.gyr = marg::Vec3(0, 0, 0.1f);
  ASSERT_EQ(f.update(s), UpdateStatus::Ok);
  EXPECT_TRUE(f.diagnostics().flags & marg::flag::kAccRejected);
  EXPECT_NEAR(marg::quat_angle<double>(f.orientation().cast<double>(), q0.cast<double>()), 1e-3, 1e-6);
  for (int k = 2; k <= 101; ++k) {
    s = level(k * 10000);
    s.mag = marg::Vec3(kNaN, 1, 1);
    s.gyr = marg::Vec3(0, 0, 0.1f);
    ASSERT_EQ(f.update(s), UpdateStatus::Ok);
    EXPECT_TRUE(f.diagnostics().flags & marg::flag::kMagRejected);
  }
  // 1.01 s at 0.1 rad/s about the vertical: the heading moved with the gyro, no tilt appeared.
  EXPECT_NEAR(marg::euler_zyx<float>(f.orientation()).yaw, 0.101f, 2e-3f);
  EXPECT_LT(synth::tilt_deg(f.orientation(), marg::quat_identity<double>()), 0.01);
}

TEST(BaselineBadSensor, FqaHoldsWithoutAPair) {
  marg::Fqa f;
  ASSERT_EQ(f.update(level(0)), UpdateStatus::Initialised);
  const marg::Quat q0 = f.orientation();
  marg::MargSample s = synth::static_sample(marg::quat_from_euler_zyx<double>(0.5, 0.2, 1.0), 10000);
  s.mag = marg::Vec3::Zero();
  EXPECT_EQ(f.update(s), UpdateStatus::Ok);
  EXPECT_EQ(f.orientation(), q0);
  EXPECT_EQ(f.counters().held, 1u);
  s.t_us = 20000;
  s.mag = s.acc;  // parallel: heading undefined
  EXPECT_EQ(f.update(s), UpdateStatus::Ok);
  EXPECT_EQ(f.orientation(), q0);
  EXPECT_EQ(f.counters().held, 2u);
}

// The shared plausibility gate (marg/plausibility.hpp, the AGOF core's bounds): one gyro
// sample of 1e6 rad/s and ±1e30 in the accelerometer and the magnetometer, on moving data,
// are screened out and counted, and the run stays with the clean one. Without the gate
// (bounds 0), the one gyro sample wrecks the filters that integrate it.
template <class F>
double screened_run(std::decay_t<decltype(std::declval<F&>().settings())> st,
                    bool& gyro_used, F* out = nullptr) {
  synth::Options o;
  o.duration_s = 20.0;
  const synth::Data d = synth::make(o);
  F f(st), clean(st);
  gyro_used = false;
  for (std::size_t k = 0; k < d.samples.size(); ++k) {
    marg::MargSample s = d.samples[k];
    (void)clean.update(s);
    if (k == 500) s.gyr = marg::Vec3(1e6f, 1e6f, 1e6f);
    if (k == 600) s.acc[0] = 1e30f;
    if (k == 700) s.mag[2] = -1e30f;
    const UpdateStatus st_k = f.update(s);
    if (k == 500) gyro_used = st_k == UpdateStatus::Ok;
    if (k == 500 || k == 600 || k == 700) {
      if (st.max_gyro_rad_s > 0.0f) { EXPECT_TRUE(f.diagnostics().flags & marg::flag::kImplausible) << k; }
    }
    if (k == 600 && st.max_acc_m_s2 > 0.0f) { EXPECT_TRUE(f.diagnostics().flags & marg::flag::kAccInvalid); }
    if (k == 700 && st.max_mag_uT > 0.0f) { EXPECT_TRUE(f.diagnostics().flags & marg::flag::kMagInvalid); }
    EXPECT_TRUE(f.orientation().allFinite()) << k;
  }
  if (out) *out = f;
  const marg::Quat a = f.orientation(), b = clean.orientation();
  return marg::quat_angle<float>(a, b) * 180.0 / marg::kPi<double>;
}

template <class F>
void check_gate(bool integrates_gyro) {
  auto st = F().settings();
  EXPECT_FLOAT_EQ(st.max_gyro_rad_s, marg::AgofSettings::product_default().max_gyro_rad_s);
  EXPECT_FLOAT_EQ(st.max_acc_m_s2, marg::AgofSettings::product_default().max_acc_m_s2);
  EXPECT_FLOAT_EQ(st.max_mag_uT, marg::AgofSettings::product_default().max_mag_uT);
  bool gyro_used = true;
  F f(st);
  EXPECT_LT(screened_run<F>(st, gyro_used, &f), 0.5);
  EXPECT_EQ(gyro_used, !integrates_gyro);  // BadGyro where the gyro is used (FQA ignores it)
  EXPECT_EQ(f.counters().implausible.gyro, 1u);
  EXPECT_EQ(f.counters().implausible.acc, 1u);
  EXPECT_EQ(f.counters().implausible.mag, 1u);
  if (integrates_gyro) {
    st.max_gyro_rad_s = st.max_acc_m_s2 = st.max_mag_uT = 0.0f;
    EXPECT_GT(screened_run<F>(st, gyro_used), 5.0);  // the gate is what keeps it out
    EXPECT_TRUE(gyro_used);
  }
}

TEST(BaselinePlausibility, KfScreensHugeValuesLikeAgof) { check_gate<marg::Kf>(true); }
TEST(BaselinePlausibility, GdaScreensHugeValuesLikeAgof) { check_gate<marg::Gda>(true); }
TEST(BaselinePlausibility, FqaScreensHugeValuesLikeAgof) { check_gate<marg::Fqa>(false); }

TEST(BaselinePlausibility, AgofPaperPresetHasTheGate) {
  const auto s = marg::AgofSettings::paper();
  EXPECT_FLOAT_EQ(s.max_gyro_rad_s, marg::kPlausibleGyroRadS);
  EXPECT_FLOAT_EQ(s.max_acc_m_s2, marg::kPlausibleAccMs2);
  EXPECT_FLOAT_EQ(s.max_mag_uT, marg::kPlausibleMagUt);
  marg::Agof f(s);
  ASSERT_EQ(f.update(level(0)), UpdateStatus::Initialised);
  marg::MargSample m = level(10000);
  m.gyr = marg::Vec3(1e6f, 1e6f, 1e6f);
  EXPECT_EQ(f.update(m), UpdateStatus::BadGyro);
  EXPECT_EQ(f.counters().gyro_implausible, 1u);
}

}  // namespace
