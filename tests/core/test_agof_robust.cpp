// Robustness extensions of the float AGOF core on synthetic data with exact truth:
// implausible samples kept out of every state, fast re-convergence after a large persistent
// disagreement (90° and 180°), IMU-only (6D) operation, the windowed and self-consistent
// field reference.
#include <gtest/gtest.h>

#include <cmath>

#include "marg/agof.hpp"
#include "synthetic.hpp"

namespace {
using marg::UpdateStatus;
using marg_test::angle_deg;
using marg_test::Q4;
using marg_test::slow_motion;
using marg_test::SynthConfig;
using marg_test::V3;

using marg_test::kDeg;

double inclination_deg(const marg::Quat& est, const Q4& truth) {
  const V3 ue = marg::rotate_to_sensor<double>(est.cast<double>(), V3(0, 0, 1));
  const V3 ut = marg::rotate_to_sensor<double>(truth, V3(0, 0, 1));
  return std::acos(std::clamp(ue.dot(ut), -1.0, 1.0)) / kDeg;
}

TEST(AgofPlausibility, HugeGyroSampleSkippedAndCounted) {
  auto rec = marg_test::synthesise(slow_motion(20.0));
  marg::Agof ref, f;
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    marg::MargSample s = rec.samples[k];
    (void)ref.update(s);
    if (k == 1000) s.gyr = marg::Vec3(1e6f, -1e6f, 1e6f);
    const UpdateStatus st = f.update(s);
    if (k == 1000) {
      EXPECT_EQ(st, UpdateStatus::BadGyro);
      EXPECT_TRUE(f.diagnostics().flags & marg::flag::kImplausible);
    }
  }
  EXPECT_EQ(f.counters().gyro_implausible, 1u);
  // One 10 ms step lost (the next sample integrates across it): the same orientation.
  EXPECT_LT(angle_deg(f.orientation(), rec.truth.back()), 2.0);
  EXPECT_LT(marg::quat_angle<float>(f.orientation(), ref.orientation()) / kDeg, 0.5);
}

TEST(AgofPlausibility, HugeFiniteValuesNeverReachTheState) {
  // ±1e30 in a channel every 97th sample: each channel rejected, flagged, counted; the
  // low-passes, rest detector, bias and field reference never see them.
  auto rec = marg_test::synthesise(slow_motion(60.0));
  marg::Agof f;
  std::uint32_t gyro = 0, acc = 0, mag = 0;
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    marg::MargSample s = rec.samples[k];
    if (k > 10 && k % 97 == 0) {
      const float v = (k / 97) % 2 ? 1e30f : -1e30f;
      switch ((k / 97) % 3) {
        case 0: s.gyr[k % 3] = v; ++gyro; break;
        case 1: s.acc[k % 3] = v; ++acc; break;
        default: s.mag[k % 3] = v; ++mag; break;
      }
      (void)f.update(s);
      EXPECT_TRUE(f.diagnostics().flags & marg::flag::kImplausible) << k;
    } else {
      (void)f.update(s);
    }
    ASSERT_TRUE(f.orientation().allFinite());
  }
  EXPECT_EQ(f.counters().gyro_implausible, gyro);
  EXPECT_EQ(f.counters().acc_implausible, acc);
  EXPECT_EQ(f.counters().mag_implausible, mag);
  EXPECT_LT(angle_deg(f.orientation(), rec.truth.back()), 2.0);
  EXPECT_TRUE(f.diagnostics().gyro_bias.allFinite());
  EXPECT_LT(f.diagnostics().gyro_bias.norm(), 0.01f);
}

TEST(AgofPlausibility, BoundFollowsAKnownFullScale) {
  auto s = marg::AgofSettings::product_default();
  EXPECT_FLOAT_EQ(marg::plausible_limit(0.0f, s.max_gyro_rad_s), 75.0f);
  EXPECT_FLOAT_EQ(marg::plausible_limit(34.9f, s.max_gyro_rad_s), 1.25f * 34.9f);
  EXPECT_FLOAT_EQ(marg::plausible_limit(100.0f, s.max_gyro_rad_s), 75.0f);
  EXPECT_FLOAT_EQ(marg::plausible_limit(0.0f, 0.0f), 0.0f);
  s.mag_range_uT = 400.0f;
  marg::Agof f(s);
  marg::MargSample m;
  m.acc = marg::Vec3(0, 0, 9.81f);
  m.mag = marg::Vec3(20, 0, -45);
  ASSERT_EQ(f.update(m), UpdateStatus::Initialised);
  m.t_us = 10000;
  m.mag = marg::Vec3(600, 0, -45);  // beyond 1.25 × 400 µT
  EXPECT_EQ(f.update(m), UpdateStatus::Ok);
  EXPECT_TRUE(f.diagnostics().flags & marg::flag::kMagInvalid);
  EXPECT_EQ(f.counters().mag_implausible, 1u);
}

// A bogus gyro stretch turns the estimate by `angle` about `axis` (sensor frame) while the
// truth stays put; the time until the estimate is within 2° again is returned (s).
double recovery_time_s(const V3& axis, double angle, marg::AgofSettings s, double* final_deg = nullptr) {
  SynthConfig c = slow_motion(40.0);
  c.omega = [](double) { return V3::Zero(); };
  auto rec = marg_test::synthesise(c);
  marg::Agof f(s);
  const std::size_t start = 1000, len = 100;  // 1 s of bogus rate from 10 s
  const marg::Vec3 w = (axis.normalized() * (angle / (len * 0.01))).cast<float>();
  double recovered = -1.0;
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    marg::MargSample m = rec.samples[k];
    if (k > start && k <= start + len) m.gyr += w;
    (void)f.update(m);
    const double err = angle_deg(f.orientation(), rec.truth[k]);
    if (k > start + len) {
      if (err < 2.0 && recovered < 0) recovered = (k - start - len) * 0.01;
      if (err >= 2.0) recovered = -1.0;  // must stay within 2°
    }
    if (k == start + len) { EXPECT_GT(err, angle / kDeg - 10.0); }  // the stretch did turn it
  }
  if (final_deg) *final_deg = angle_deg(f.orientation(), rec.truth.back());
  return recovered < 0 ? 1e9 : recovered;
}

TEST(AgofRecovery, NinetyAndOneEightyDegreesWithinFiveSeconds) {
  const auto s = marg::AgofSettings::product_default();
  for (const V3& axis : {V3(1, 0, 0), V3(0, 0, 1), V3(1, 1, 1)}) {
    for (double a : {90.0, 180.0}) {
      const double t = recovery_time_s(axis, a * kDeg, s);
      EXPECT_LE(t, 5.0) << "axis " << axis.transpose() << " angle " << a;
      RecordProperty("recovery_s_" + std::to_string(static_cast<int>(a)), std::to_string(t));
    }
  }
}

TEST(AgofRecovery, WithoutItALowGainTakesMinutes) {
  // A low gain (β = 0.01, the default before the re-tune, ~0.57°/s) without the rule.
  auto s = marg::AgofSettings::product_default();
  s.beta = 0.01f;
  s.recover_angle_rad = 0.0f;
  double final_deg = 0;
  EXPECT_GT(recovery_time_s(V3(0, 0, 1), 90.0 * kDeg, s, &final_deg), 5.0);
  EXPECT_GT(final_deg, 20.0);
}

TEST(AgofRecovery, FortyRadPerSecondOnAllAxesForOnePointFourSeconds) {
  // The review's corruption: 140 samples of 40 rad/s on every gyro axis (within the
  // plausibility bound, so integrated), then the true rates again.
  auto rec = marg_test::synthesise(slow_motion(40.0));
  marg::Agof f;
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    marg::MargSample m = rec.samples[k];
    if (k >= 1000 && k < 1140) m.gyr = marg::Vec3(40, 40, 40);
    (void)f.update(m);
    if (k >= 1140 + 500 + 200) { EXPECT_LT(angle_deg(f.orientation(), rec.truth[k]), 2.0) << k; }
  }
  EXPECT_GE(f.counters().recoveries, 1u);
}

TEST(AgofRecovery, NeverOnCleanMotion) {
  auto rec = marg_test::synthesise(slow_motion(60.0));
  marg::Agof f;
  for (const auto& m : rec.samples) (void)f.update(m);
  EXPECT_EQ(f.counters().recoveries, 0u);
}

marg::MargSample without_mag(marg::MargSample m) {
  m.mag = marg::Vec3::Constant(std::numeric_limits<float>::quiet_NaN());
  return m;
}

TEST(AgofImuOnly, MagnetometerAbsentFromStart) {
  auto rec = marg_test::synthesise(slow_motion(30.0));
  marg::Agof f;  // product default: imu_after_s = 1
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    const UpdateStatus st = f.update(without_mag(rec.samples[k]));
    if (k < 100) { EXPECT_EQ(st, UpdateStatus::WaitingForInit) << k; }
    if (k == 100) { EXPECT_EQ(st, UpdateStatus::Initialised); }
    if (k >= 100) { EXPECT_TRUE(f.diagnostics().flags & marg::flag::kImuOnly) << k; }
    if (k > 600) { EXPECT_LT(inclination_deg(f.orientation(), rec.truth[k]), 1.5) << k; }
  }
  EXPECT_EQ(f.counters().imu_only, f.counters().advanced);
}

TEST(AgofImuOnly, UseMagOffIgnoresAPresentField) {
  auto s = marg::AgofSettings::product_default();
  s.use_mag = false;
  SynthConfig c = slow_motion(30.0);
  auto rec = marg_test::synthesise(c);
  marg::Agof f(s);
  EXPECT_EQ(f.update(rec.samples[0]), UpdateStatus::Initialised);  // at once, from the accelerometer
  const marg::Quat q0 = f.orientation();
  // Heading 0 by construction; the truth's heading is not 0, so only the inclination agrees.
  EXPECT_LT(inclination_deg(q0, rec.truth[0]), 0.5);
  for (std::size_t k = 1; k < rec.samples.size(); ++k) {
    (void)f.update(rec.samples[k]);
    EXPECT_TRUE(f.diagnostics().flags & marg::flag::kImuOnly);
    EXPECT_TRUE(f.diagnostics().flags & marg::flag::kMagRejected);
    EXPECT_LT(inclination_deg(f.orientation(), rec.truth[k]), 1.5) << k;
  }
  EXPECT_EQ(f.counters().mag_rejected, f.counters().advanced - 1);
}

TEST(AgofImuOnly, MagnetometerDyingMidRunThenReturning) {
  auto rec = marg_test::synthesise(slow_motion(60.0));
  marg::Agof f;
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    const bool dead = k >= 2000 && k < 4000;
    (void)f.update(dead ? without_mag(rec.samples[k]) : rec.samples[k]);
    const bool imu = f.diagnostics().flags & marg::flag::kImuOnly;
    if (k < 2000 || k >= 4000) { EXPECT_FALSE(imu) << k; }
    if (k >= 2100 && k < 4000) { EXPECT_TRUE(imu) << k; }  // after imu_after_s
    EXPECT_LT(angle_deg(f.orientation(), rec.truth[k]), k < 300 ? 180.0 : 3.0) << k;
  }
}

TEST(AgofImuOnly, FieldAfterAnAccelerometerOnlyStartConvergesWithoutAJump) {
  auto rec = marg_test::synthesise(slow_motion(40.0));
  marg::Agof f;
  const double max_step_deg = 2.0 * f.settings().startup_beta * 0.01 / kDeg + 0.5 / 100.0 * 1.0;
  marg::Quat prev;
  bool have_prev = false;
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    const bool absent = k < 1000;
    (void)f.update(absent ? without_mag(rec.samples[k]) : rec.samples[k]);
    if (!f.initialised()) continue;
    if (have_prev && k > 1000) {
      // The estimate moves by the gyro plus at most the correction rate: no jump.
      const marg::Quat truth_step =
          marg::quat_mul<double>(marg::quat_conj<double>(rec.truth[k - 1]), rec.truth[k]).cast<float>();
      const marg::Quat est_step = marg::quat_mul<float>(marg::quat_conj<float>(prev), f.orientation());
      EXPECT_LT(marg::quat_angle<float>(est_step, truth_step) / kDeg, max_step_deg) << k;
    }
    prev = f.orientation();
    have_prev = true;
    if (k > 1000 + 800) { EXPECT_LT(angle_deg(f.orientation(), rec.truth[k]), 2.0) << k; }
  }
  EXPECT_FALSE(f.diagnostics().flags & marg::flag::kImuOnly);
}

TEST(AgofFieldReference, StartupWindowAveragesTheFirstSeconds) {
  // The first field sample is 8 µT off in norm; a single-sample reference would gate the
  // true field out (a 4 µT gate), the start-up mean does not.
  auto rec = marg_test::synthesise(slow_motion(20.0));
  rec.samples[0].mag *= 1.16f;
  auto s = marg::AgofSettings::product_default();
  s.mag_gate_uT = 4.0f;
  marg::Agof f(s);
  for (const auto& m : rec.samples) (void)f.update(m);
  EXPECT_EQ(f.counters().mag_rejected, 0u);
  s.field_window = false;
  marg::Agof g(s);
  for (const auto& m : rec.samples) (void)g.update(m);
  EXPECT_GT(g.counters().mag_rejected, 500u);
}

// 60 s beside a steel desk (a steady 15 µT disturbance, a changed dip), then away again.
TEST(AgofFieldReference, SteelDeskThenAway) {
  SynthConfig c = slow_motion(150.0);
  c.omega = [](double t) { return t < 10 || (t > 70 && t < 80) ? V3(0, 0, 0.1) : V3::Zero(); };
  c.mag_dist = [](double t) { return t >= 20 && t < 80 ? V3(-8.0, 6.0, 11.0) : V3::Zero(); };
  auto rec = marg_test::synthesise(c);
  for (float consistent : {0.0f, 3.0f}) {
    auto s = marg::AgofSettings::product_default();
    s.field_consistent_s = consistent;
    marg::Agof f(s);
    marg::Vec3 home = marg::Vec3::Zero();
    double worst = 0;
    for (std::size_t k = 0; k < rec.samples.size(); ++k) {
      (void)f.update(rec.samples[k]);
      if (k == 1900) home = f.mag_reference();
      if (k > 500) worst = std::max(worst, angle_deg(f.orientation(), rec.truth[k]));
    }
    EXPECT_LT(worst, 5.0) << consistent;
    EXPECT_LT(angle_deg(f.orientation(), rec.truth.back()), 2.0) << consistent;
    // Away from the desk the reference is the first field again.
    EXPECT_LT((f.mag_reference() - home).norm(), 0.02f) << consistent;
  }
  // The wait before a rejected field is re-learned: on the BROAD and TYREX recordings every
  // wait up to 20 s scores the same at the product default (docs/agof-tuning.md, sensitivity),
  // but here 3 s learns the steady desk as the reference and ends off (why tools/tune-agof
  // fixes the wait at 20 s).
  for (float wait : {3.0f, 20.0f}) {
    auto s = marg::AgofSettings::product_default();
    s.max_reject_s = wait;
    marg::Agof f(s);
    marg::Vec3 home = marg::Vec3::Zero();
    for (std::size_t k = 0; k < rec.samples.size(); ++k) {
      (void)f.update(rec.samples[k]);
      if (k == 1900) home = f.mag_reference();
    }
    const double final_deg = angle_deg(f.orientation(), rec.truth.back());
    if (wait < 5.0f) {
      EXPECT_EQ(f.counters().reject_timeouts, 1u);
      EXPECT_GT((f.mag_reference() - home).norm(), 0.1f);
      EXPECT_GT(final_deg, 2.0);
    } else {
      EXPECT_EQ(f.counters().reject_timeouts, 0u);
      EXPECT_LT(final_deg, 2.0);
    }
  }
}

// The same desk with re-learning reached through the consistency rule (with the default's 12 uT
// gate and 20 s wait the test above never re-learns; with a 3 s wait it learns the desk, steady
// and so self-consistent, and keeps it). With a 4 uT gate the
// desk's field is rejected; being steady it is self-consistent, so after the 10 s timeout it is
// learned as the reference. Away from the desk the Earth's field is rejected in turn and, once it
// has been consistent for field_consistent_s, learned back: one timeout at the desk, one away.
// The older rule (field_consistent_s = 0) re-learns from the first samples after the timeout,
// mid-transition, and ends further off with a reference that is not the first one.
TEST(AgofFieldReference, SteelDeskThenAwayWithRelearning) {
  SynthConfig c = slow_motion(150.0);
  c.omega = [](double t) { return t < 10 || (t > 70 && t < 80) ? V3(0, 0, 0.1) : V3::Zero(); };
  c.mag_dist = [](double t) { return t >= 20 && t < 80 ? V3(-8.0, 6.0, 11.0) : V3::Zero(); };
  auto rec = marg_test::synthesise(c);
  struct Run {
    unsigned timeouts;
    double worst, final_deg, ref_off_uT, desk_off_uT;
  };
  const auto run = [&](float consistent_s) {
    auto s = marg::AgofSettings::product_default();
    s.mag_gate_uT = 4.0f;
    s.max_reject_s = 10.0f;
    s.field_consistent_s = consistent_s;
    marg::Agof f(s);
    marg::Vec3 home = marg::Vec3::Zero(), at_desk = marg::Vec3::Zero();
    double worst = 0;
    for (std::size_t k = 0; k < rec.samples.size(); ++k) {
      (void)f.update(rec.samples[k]);
      if (k == 1900) home = f.mag_reference();    // before the desk
      if (k == 7500) at_desk = f.mag_reference();  // 75 s: the desk's field learned
      if (k > 500) worst = std::max(worst, angle_deg(f.orientation(), rec.truth[k]));
    }
    return Run{static_cast<unsigned>(f.counters().reject_timeouts), worst,
               angle_deg(f.orientation(), rec.truth.back()), (f.mag_reference() - home).norm(),
               (at_desk - home).norm()};
  };
  const Run gated = run(3.0f);
  EXPECT_EQ(gated.timeouts, 1u);           // the desk only: away, the Earth's field is re-learned
  EXPECT_GT(gated.desk_off_uT, 0.1);       // at the desk the reference was the desk's field
  EXPECT_LT(gated.ref_off_uT, 0.005);      // and away from it the first one again
  EXPECT_LT(gated.worst, 1.5);
  EXPECT_LT(gated.final_deg, 0.5);
  const Run older = run(0.0f);
  EXPECT_GT(older.timeouts, gated.timeouts);
  EXPECT_GT(older.ref_off_uT, 0.01);
  EXPECT_GT(older.final_deg, 1.0);
}

TEST(AgofFieldReference, AnInconsistentFieldIsNeverLearned) {
  // Walking along steel shelves: a disturbance that keeps changing for 60 s.
  SynthConfig c = slow_motion(90.0);
  c.mag_dist = [](double t) {
    // Always far outside the norm gate, never the same for long.
    return t >= 20 && t < 80
               ? V3(-15.0 + 6.0 * std::sin(1.3 * t), 6.0 * std::cos(0.9 * t), 15.0 + 6.0 * std::sin(2.1 * t))
               : V3::Zero();
  };
  auto rec = marg_test::synthesise(c);
  auto s = marg::AgofSettings::product_default();
  s.mag_gate_uT = 4.0f;      // the rule is about re-learning after a rejection timeout:
  s.max_reject_s = 10.0f;    // the tuned default (12 µT, no timeout) never re-learns at all
  s.field_consistent_s = 3.0f;
  marg::Agof f(s);
  for (const auto& m : rec.samples) (void)f.update(m);
  EXPECT_EQ(f.counters().reject_timeouts, 0u);
  EXPECT_LT(angle_deg(f.orientation(), rec.truth.back()), 3.0);
  s.field_consistent_s = 0.0f;  // the older rule re-learns whatever is there after 10 s
  marg::Agof g(s);
  for (const auto& m : rec.samples) (void)g.update(m);
  EXPECT_GT(g.counters().reject_timeouts, 0u);
}

}  // namespace
