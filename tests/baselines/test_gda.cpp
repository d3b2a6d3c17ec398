// GDA (Madgwick's gradient-descent MARG filter): frame check, convergence on exact synthetic
// data from a wrong start, gyro bias drift compensation, and the x-io half-length quirk.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "baseline_synthetic.hpp"
#include "marg/gda.hpp"

namespace {

using synth::kDeg;

TEST(Gda, PresetsHoldThePaperAndXioValues) {
  const marg::GdaSettings p = marg::GdaSettings::paper();
  EXPECT_NEAR(p.beta, 0.0756f, 1e-4f);  // √(3/4)·5 °/s
  EXPECT_NEAR(p.zeta, 0.0030f, 1e-4f);  // √(3/4)·0.2 °/s²
  EXPECT_EQ(p.field, marg::GdaFieldReference::Paper);
  const marg::GdaSettings x = marg::GdaSettings::xio();
  EXPECT_FLOAT_EQ(x.beta, 0.12f);
  EXPECT_EQ(x.zeta, 0.0f);
  EXPECT_EQ(x.field, marg::GdaFieldReference::XioHalfLength);
  EXPECT_TRUE(x.use_stale_mag);
}

// Madgwick's frame is ours: a level sensor facing magnetic north is the identity, and stays so.
TEST(Gda, LevelNorthIsIdentityInBothPresets) {
  for (marg::GdaSettings st : {marg::GdaSettings::paper(), marg::GdaSettings::xio()}) {
    st.init = marg::GdaInit::Triad;  // BROAD's start is 180° off here (see the next test)
    marg::Gda f(st);
    const synth::Quatd id = marg::quat_identity<double>();
    ASSERT_EQ(f.update(synth::static_sample(id, 0)), marg::UpdateStatus::Initialised);
    EXPECT_LT(synth::angle_deg(f.orientation(), id), 1e-3);
    for (int k = 1; k <= 500; ++k)
      ASSERT_EQ(f.update(synth::static_sample(id, k * 10000)), marg::UpdateStatus::Ok);
    EXPECT_LT(synth::angle_deg(f.orientation(), id), 0.05);
  }
  // And a sensor yawed 90° left (its x axis to the west) reads yaw +90° in NWU.
  marg::Gda f;
  const synth::Quatd west = marg::quat_from_euler_zyx<double>(0.0, 0.0, 90.0 * kDeg);
  ASSERT_EQ(f.update(synth::static_sample(west, 0)), marg::UpdateStatus::Initialised);
  for (int k = 1; k <= 100; ++k) (void)f.update(synth::static_sample(west, k * 10000));
  EXPECT_NEAR(marg::euler_zyx<float>(f.orientation()).yaw, 90.0f * static_cast<float>(kDeg), 1e-3f);
}

// BROAD's start orientation is right only when the sensor's y axis points north.
TEST(Gda, BroadExampleInitIsTriadOnlyWithYNorth) {
  marg::Quat qb, qt;
  const synth::Quatd y_north = marg::quat_from_euler_zyx<double>(0.0, 0.0, -90.0 * kDeg);
  const marg::MargSample s = synth::static_sample(y_north, 0);
  ASSERT_TRUE(marg::Gda::broad_example_init(s.acc, s.mag, qb));
  ASSERT_TRUE(marg::triad_nwu<float>(s.acc, s.mag, qt));
  EXPECT_LT(marg::quat_angle<float>(qb, qt), 1e-5f);
  const marg::MargSample s2 = synth::static_sample(marg::quat_identity<double>(), 0);
  ASSERT_TRUE(marg::Gda::broad_example_init(s2.acc, s2.mag, qb));
  EXPECT_NEAR(marg::quat_angle<float>(qb, marg::quat_identity<float>()), 3.14159f, 1e-3f);
  EXPECT_FALSE(marg::Gda::broad_example_init(marg::Vec3(0, 0, 9.81f), marg::Vec3(0, 0, -40), qb));
}

struct ConvergenceCase {
  const char* name;
  marg::GdaSettings settings;
  double rms_bound_deg, max_bound_deg;
};
// ctest shows a parameter through PrintTo (otherwise as raw bytes).
void PrintTo(const ConvergenceCase& c, std::ostream* os) { *os << c.name; }

marg::GdaSettings paper_without_bias() {
  marg::GdaSettings s = marg::GdaSettings::paper();
  s.zeta = 0.0f;
  return s;
}

// Exact data, start 90° off. The paper takes the gradient at the previous estimate against the
// current measurement, and its step has the fixed size β whatever the error, so on a moving
// trajectory the estimate keeps chattering about the truth by a few tenths of a degree (with
// or without ζ: the paper_zeta0 case shows it is not the bias estimate).
class GdaWrongStart : public ::testing::TestWithParam<ConvergenceCase> {};

TEST_P(GdaWrongStart, ConvergesOnExactMotion) {
  const ConvergenceCase& c = GetParam();
  synth::Options o;
  o.duration_s = 120.0;
  const synth::Data d = synth::make(o);
  marg::GdaSettings st = c.settings;
  st.init = marg::GdaInit::Triad;
  marg::Gda f(st);
  const synth::Quatd wrong = marg::quat_mul<double>(
      d.truth[0], marg::quat_from_euler_zyx<double>(50 * kDeg, -40 * kDeg, 70 * kDeg));
  ASSERT_EQ(f.update(synth::static_sample(wrong, d.samples[0].t_us - 10000)),
            marg::UpdateStatus::Initialised);
  const synth::RunResult r = synth::run(f, d, 60.0, o.rate_hz);
  EXPECT_EQ(r.not_advanced, 0u);
  EXPECT_LT(r.rms_deg, c.rms_bound_deg);
  EXPECT_LT(r.max_deg, c.max_bound_deg);
  std::printf("  %s: RMS %.3f°, max %.3f° after 60 s\n", c.name, r.rms_deg, r.max_deg);
}

INSTANTIATE_TEST_SUITE_P(
    Presets, GdaWrongStart,
    ::testing::Values(ConvergenceCase{"paper", marg::GdaSettings::paper(), 0.6, 1.2},
                      ConvergenceCase{"paper_zeta0", paper_without_bias(), 0.6, 1.2},
                      ConvergenceCase{"xio", marg::GdaSettings::xio(), 0.4, 1.0}),
    [](const ::testing::TestParamInfo<ConvergenceCase>& i) { return std::string(i.param.name); });

TEST(Gda, PaperEstimatesGyroBias) {
  synth::Options o;
  o.duration_s = 300.0;
  o.gyro_bias = synth::Vec3d(0.02, -0.015, 0.01);
  o.gyro_noise = 0.002;
  o.acc_noise = 0.05;
  o.mag_noise = 0.5;
  const synth::Data d = synth::make(o);
  marg::Gda with_bias(marg::GdaSettings::paper());
  marg::GdaSettings nb = marg::GdaSettings::paper();
  nb.zeta = 0.0f;
  marg::Gda without(nb);
  const synth::RunResult r1 = synth::run(with_bias, d, 200.0, o.rate_hz);
  const synth::RunResult r0 = synth::run(without, d, 200.0, o.rate_hz);
  const float bias_err = (with_bias.gyro_bias() - o.gyro_bias.cast<float>()).norm();
  std::printf("  bias error %.4f rad/s; RMS with ζ %.3f°, without %.3f°\n", bias_err, r1.rms_deg,
              r0.rms_deg);
  EXPECT_LT(bias_err, 5e-3f) << with_bias.gyro_bias().transpose();
  EXPECT_LT(r1.rms_deg, 1.0);
  EXPECT_LT(r1.rms_deg, 0.7 * r0.rms_deg);  // the compensation must pay off
  EXPECT_EQ(without.gyro_bias(), marg::Vec3::Zero());
}

// The x-io quirk halves the field reference: away from the truth the magnetometer rows then
// pull with a different weight than the paper's, so the two modes take different steps; at the
// truth both references are consistent and both stay there (up to the normalised step's
// chatter, which turns float rounding into full β-sized steps).
TEST(Gda, HalfLengthFieldChangesTheStepOnlyOffTruth) {
  const synth::Quatd q0 = marg::quat_from_euler_zyx<double>(0.2, -0.3, 1.0);
  for (const bool off : {false, true}) {
    marg::GdaSettings a = marg::GdaSettings::xio();
    a.init = marg::GdaInit::Triad;
    marg::GdaSettings b = a;
    b.field = marg::GdaFieldReference::Paper;
    marg::Gda fa(a), fb(b);
    const synth::Quatd start =
        off ? marg::quat_mul<double>(q0, marg::quat_from_euler_zyx<double>(0.0, 0.0, 0.3)) : q0;
    ASSERT_EQ(fa.update(synth::static_sample(start, 0)), marg::UpdateStatus::Initialised);
    ASSERT_EQ(fb.update(synth::static_sample(start, 0)), marg::UpdateStatus::Initialised);
    for (int k = 1; k <= 50; ++k) {
      ASSERT_EQ(fa.update(synth::static_sample(q0, k * 10000)), marg::UpdateStatus::Ok);
      ASSERT_EQ(fb.update(synth::static_sample(q0, k * 10000)), marg::UpdateStatus::Ok);
    }
    const double ea = synth::angle_deg(fa.orientation(), q0);
    const double eb = synth::angle_deg(fb.orientation(), q0);
    if (off) {
      EXPECT_GT(std::abs(ea - eb), 0.05) << ea << " " << eb;
      EXPECT_LT(ea, 17.2);  // both moved toward the truth from 17.2°
      EXPECT_LT(eb, 17.2);
    } else {
      EXPECT_LT(ea, 0.2);
      EXPECT_LT(eb, 0.2);
    }
  }
}

}  // namespace
