// The float core's heading extensions (AgofSettings::mag_rate_gain, heading_zeta,
// mag_catchup, rested_heading_beta) on synthetic data with exact truth.
#include <gtest/gtest.h>

#include <cmath>

#include "marg/agof.hpp"
#include "marg/fixed_boundary.hpp"
#include "synthetic.hpp"

namespace {

using marg_test::heading_tilt_deg;
using marg_test::SynthConfig;
using marg_test::synthesise;
using marg_test::V3;

using marg_test::kDeg;

// The product default without the parts that would act on these scenarios by themselves:
// no start-up phase, no recovery (the heading errors here are meant to be corrected at the
// gain), no hard-iron estimate, no re-learning (the disturbances here are meant to be
// rejected throughout), and the gain these scenarios' expectations are written for.
marg::AgofSettings base() {
  marg::AgofSettings s = marg::AgofSettings::product_default();
  s.beta = 0.03f;
  s.max_reject_s = 0.0f;
  s.startup_s = 0.0f;
  s.recover_angle_rad = 0.0f;
  s.mag_offset = false;
  s.field_window = false;
  s.heading_beta = 0.0f;
  s.mag_rate_gain = false;
  s.heading_zeta = 0.0f;
  s.mag_catchup = 0.0f;
  s.rested_heading_beta = 0.0f;
  return s;
}

// Keeps the magnetometer fresh on one sample in `every` (the others repeat it, flagged stale).
void thin_mag(marg_test::SynthRecord& r, int every) {
  marg::Vec3 held = r.samples[0].mag;
  for (std::size_t k = 0; k < r.samples.size(); ++k) {
    if (k % static_cast<std::size_t>(every) == 0) {
      held = r.samples[k].mag;
    } else {
      r.samples[k].mag = held;
      r.samples[k].mag_fresh = false;
    }
  }
}

// The heading error after `t_s` of a sensor at rest whose first field sample is turned by
// 30° about the vertical (it initialises 30° off; later samples give the true field).
/// The heading error (deg) at the end of a run of the filter over the whole record.
double final_heading_deg(const marg::AgofSettings& s, const marg_test::SynthRecord& r) {
  marg::Agof f(s);
  for (const auto& x : r.samples) (void)f.update(x);
  double h = 0, tilt = 0;
  heading_tilt_deg(f.orientation(), r.truth.back(), h, tilt);
  return h;
}

double heading_after(const marg::AgofSettings& s, int mag_every, double t_s) {
  SynthConfig c;
  c.rate_hz = 200.0;
  c.duration_s = t_s;
  auto r = synthesise(c);
  thin_mag(r, mag_every);
  const marg::Quat turn = marg::quat_from_axis_angle<float>(marg::Vec3(0, 0, 1), 30.0f * marg::kPi<float> / 180.0f);
  r.samples[0].mag = marg::rotate_to_sensor<float>(turn, r.samples[0].mag);
  return final_heading_deg(s, r);
}

TEST(AgofMagRateGain, HeadingRateDoesNotDependOnTheMagnetometerRate) {
  marg::AgofSettings s = base();
  const double every_sample = heading_after(s, 1, 5.0);
  const double quarter = heading_after(s, 4, 5.0);
  s.mag_rate_gain = true;
  const double quarter_scaled = heading_after(s, 4, 5.0);
  // 30° corrected at 2β = 3.4°/s with the field on every sample: about 13° left after 5 s.
  EXPECT_NEAR(every_sample, 30.0 - 5.0 * 2.0 * 0.03 / kDeg, 1.5);
  // A field on one sample in four without the scaling: a quarter of that rate.
  EXPECT_GT(quarter - every_sample, 10.0);
  // With it, the same rate as the field on every sample.
  EXPECT_NEAR(quarter_scaled, every_sample, 0.5);
}

// A sensor turning about all axes (never at rest), a field on every sample: `a` and `b` give
// the same orientation, bit for bit, on every sample.
void expect_identical_in_motion(const marg::AgofSettings& sa, const marg::AgofSettings& sb) {
  SynthConfig c;
  c.duration_s = 5.0;
  c.omega = [](double t) { return V3(0.3 * std::sin(t), 0.2, 0.5 * std::cos(0.7 * t)); };
  c.gyro_noise = 0.01;
  c.mag_noise = 0.5;
  const auto r = synthesise(c);
  marg::Agof a(sa), b(sb);
  for (const auto& x : r.samples) {
    (void)a.update(x);
    (void)b.update(x);
    ASSERT_FALSE(b.diagnostics().flags & marg::flag::kAtRest);
    ASSERT_EQ(a.orientation(), b.orientation());
  }
}

TEST(AgofMagRateGain, AFieldOnEverySampleRunsExactlyAsWithout) {
  marg::AgofSettings s = base();
  s.mag_rate_gain = true;
  expect_identical_in_motion(base(), s);
}

// A sensor turning slowly about the vertical (never at rest) with a gyro bias about that
// axis, and a magnetic disturbance (rejected by the norm gate) from 10 to 30 s and again
// from 70 to 90 s. Returns the heading error at `probe_s` and, in bias_up, the estimated
// bias along the vertical at 70 s.
struct DriftRun {
  double heading_at_probe = 0.0;
  double bias_up_at_70 = 0.0;
  double first_below_2deg_after_30 = -1.0;  ///< s, -1 = never
};

DriftRun drift_run(const marg::AgofSettings& s, double probe_s) {
  SynthConfig c;
  c.rate_hz = 50.0;  // cheap: 4,500 samples
  c.duration_s = 90.0;
  c.omega = [](double) { return V3(0.0, 0.0, 0.2); };
  c.gyro_bias = V3(0.0, 0.0, 0.5 * kDeg);
  c.mag_dist = [](double t) {
    const bool on = (t >= 10.0 && t < 30.0) || (t >= 70.0 && t < 90.0);
    return on ? V3(0.0, 40.0, 0.0) : V3::Zero();
  };
  const auto r = synthesise(c);
  marg::Agof f(s);
  DriftRun out;
  for (std::size_t k = 0; k < r.samples.size(); ++k) {
    (void)f.update(r.samples[k]);
    const double t = static_cast<double>(r.samples[k].t_us) * 1e-6;
    double h = 0, tilt = 0;
    heading_tilt_deg(f.orientation(), r.truth[k], h, tilt);
    if (std::fabs(t - probe_s) < 1e-6) out.heading_at_probe = h;
    if (std::fabs(t - 70.0) < 1e-6) out.bias_up_at_70 = f.diagnostics().gyro_bias[2];
    if (t > 30.0 && out.first_below_2deg_after_30 < 0.0 && h < 2.0) out.first_below_2deg_after_30 = t - 30.0;
  }
  return out;
}

TEST(AgofHeadingZeta, BiasAboutTheVerticalLearnedFromTheHeading) {
  marg::AgofSettings s = base();
  const DriftRun without = drift_run(s, 90.0);
  s.heading_zeta = 0.03f;
  const DriftRun with = drift_run(s, 90.0);
  // 20 s rejected at 0.5°/s: about 10° of heading drift without a bias estimate.
  EXPECT_NEAR(without.heading_at_probe, 10.0, 1.5);
  EXPECT_EQ(without.bias_up_at_70, 0.0);
  // The heading error the first disturbance left teaches the bias (within 30 % by 70 s),
  // and the second disturbance drifts less than a third as far.
  EXPECT_GT(with.bias_up_at_70, 0.7 * 0.5 * kDeg);
  EXPECT_LT(with.bias_up_at_70, 1.3 * 0.5 * kDeg);
  EXPECT_LT(with.heading_at_probe, 0.3 * without.heading_at_probe);
}

TEST(AgofMagCatchup, HeadingDriftOfARejectionIsCorrectedSooner) {
  marg::AgofSettings s = base();
  s.heading_beta = 0.01f;  // a slow heading gain (1.1°/s against the 0.5°/s drift), so the catch-up shows
  const DriftRun without = drift_run(s, 30.0);
  s.mag_catchup = 4.0f;
  const DriftRun with = drift_run(s, 30.0);
  ASSERT_GT(without.heading_at_probe, 8.0);  // the drift of the rejected 20 s
  ASSERT_GT(without.first_below_2deg_after_30, 0.0);
  ASSERT_GT(with.first_below_2deg_after_30, 0.0);
  // Four times the gain: the drift is gone in well under half the time.
  EXPECT_LT(with.first_below_2deg_after_30, 0.4 * without.first_below_2deg_after_30);
}

// A sensor at rest whose field turns by 30° about the vertical at `turn_s` (a new room, say):
// the heading error against the truth `probe_after_s` later is how far the heading followed.
double follows_turned_field(const marg::AgofSettings& s, double turn_s, double probe_after_s) {
  SynthConfig c;
  c.rate_hz = 100.0;
  c.duration_s = turn_s + probe_after_s;
  c.gyro_noise = 0.002;
  c.acc_noise = 0.01;
  const V3 b = c.b_earth;
  const V3 turned = marg::rotate_to_earth<double>(marg::quat_from_axis_angle<double>(V3(0, 0, 1), 30.0 * kDeg), b);
  c.mag_dist = [=](double t) { return t >= turn_s ? V3(turned - b) : V3::Zero(); };
  const auto r = synthesise(c);
  return final_heading_deg(s, r);
}

TEST(AgofRestedHeadingBeta, TheSmallerGainActsOnlyOnceTheBiasWasMeasuredAtRest) {
  marg::AgofSettings s = base();  // rest detection on (0.28 rad/s, 1.5 s; bias τ 2 s)
  ASSERT_GT(s.rest_gyro_rad_s, 0.0f);
  const double full_early = follows_turned_field(s, 4.0, 3.0);
  const double full_late = follows_turned_field(s, 12.0, 3.0);
  s.rested_heading_beta = 0.005f;
  // At rest from 1.5 s, rested at 1.5 s + 3 τ = 7.5 s: until then the bias counts as
  // unknown and the heading follows the field at the full gain (2β, 3.4°/s: about 10° in
  // 3 s, turned at 4 s); turned at 12 s, at the rested gain (2 · 0.005 rad/s = 0.57°/s:
  // about 1.7° in 3 s).
  EXPECT_EQ(follows_turned_field(s, 4.0, 3.0), full_early);
  EXPECT_NEAR(full_late, 3.0 * 2.0 * 0.03 / kDeg, 1.0);
  EXPECT_NEAR(follows_turned_field(s, 12.0, 3.0), 3.0 * 2.0 * 0.005 / kDeg, 0.5);
}

TEST(AgofRestedHeadingBeta, NeverAtRestRunsExactlyAsWithout) {
  marg::AgofSettings s = base();
  s.rested_heading_beta = 0.005f;
  expect_identical_in_motion(base(), s);
}

TEST(AgofHeadingExtensions, TheFixedCoreRefusesThem) {
  marg::AgofSettings s = marg::AgofSettings::product_default_fixed();
  ASSERT_EQ(marg::to_fixed(s).unsupported, 0u);
  s.mag_rate_gain = true;
  EXPECT_EQ(marg::to_fixed(s).unsupported, marg::unsupported::kMagRateGain);
  s = marg::AgofSettings::product_default_fixed();
  s.heading_zeta = 0.001f;
  EXPECT_EQ(marg::to_fixed(s).unsupported, marg::unsupported::kHeadingZeta);
  s = marg::AgofSettings::product_default_fixed();
  s.mag_catchup = 4.0f;
  EXPECT_EQ(marg::to_fixed(s).unsupported, marg::unsupported::kMagCatchup);
  s = marg::AgofSettings::product_default_fixed();
  s.rested_heading_beta = 0.005f;
  EXPECT_EQ(marg::to_fixed(s).unsupported, marg::unsupported::kRestedHeadingBeta);
}

}  // namespace
