// The fixed core follows the float core's robustness extensions sample for sample (status and
// flags equal, orientations close): implausible samples, fast re-convergence, IMU-only
// operation, the start-up field window and heading-only field; and the per-Δt constants
// are not recomputed for µs-jittered stamps.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "fixed_pair.hpp"
#include "marg/agof.hpp"
#include "marg/agof_fixed.hpp"
#include "marg/fixed_boundary.hpp"
#include "synthetic.hpp"

namespace {
using marg::UpdateStatus;
using marg_fixed_test::angle_deg;
using marg_fixed_test::kTimerTie;
using marg_fixed_test::Pair;
using marg_test::slow_motion;
using marg_test::SynthConfig;
using marg_test::V3;
constexpr double kDeg = marg::kPi<double> / 180.0;

TEST(AgofFixedRobust, ProductDefaultConvertsWithTheNewOptions) {
  const auto d = marg::to_fixed(marg::AgofSettings::product_default_fixed());
  EXPECT_EQ(d.unsupported, 0u);
  EXPECT_EQ(d.max_gyro_q20, 75 << 20);
  EXPECT_EQ(d.max_acc_q16, 400 << 16);
  EXPECT_EQ(d.max_mag_q16, 5000 << 16);
  EXPECT_GT(d.recover_time_us, 0);
  EXPECT_EQ(d.imu_after_us, 1000000);
  EXPECT_TRUE(d.field_window);
  EXPECT_TRUE(d.mag_heading_only);
  auto s = marg::AgofSettings::product_default_fixed();
  s.field_consistent_s = 3.0f;
  EXPECT_EQ(marg::to_fixed(s).unsupported, marg::unsupported::kFieldConsistency);
  s = marg::AgofSettings::product_default_fixed();
  s.heading_beta = 0.05f;
  EXPECT_EQ(marg::to_fixed(s).unsupported, marg::unsupported::kHeadingBeta);
}

TEST(AgofFixedRobust, ImplausibleSamplesPerChannelAsTheFloatCore) {
  auto rec = marg_test::synthesise(slow_motion(30.0));
  Pair p(marg::AgofSettings::product_default_fixed(), kTimerTie);
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    marg::MargSample s = rec.samples[k];
    if (k > 10 && k % 97 == 0) {
      const float v = (k / 97) % 2 ? 1e30f : -1e6f;
      switch ((k / 97) % 3) {
        case 0: s.gyr[k % 3] = v; break;
        case 1: s.acc[k % 3] = v; break;
        default: s.mag[k % 3] = v; break;
      }
    }
    (void)p.step(s);
  }
  EXPECT_GT(p.fix.counters().gyro_implausible, 0u);
  EXPECT_EQ(p.fix.counters().gyro_implausible, p.flt.counters().gyro_implausible);
  EXPECT_EQ(p.fix.counters().acc_implausible, p.flt.counters().acc_implausible);
  EXPECT_EQ(p.fix.counters().mag_implausible, p.flt.counters().mag_implausible);
  EXPECT_LT(p.worst, 0.5);
}

TEST(AgofFixedRobust, RecoversFromOneEightyDegreesAsTheFloatCore) {
  SynthConfig c = slow_motion(30.0);
  c.omega = [](double) { return V3::Zero(); };
  auto rec = marg_test::synthesise(c);
  Pair p(marg::AgofSettings::product_default_fixed(), kTimerTie | marg::flag::kRecovering);
  const marg::Vec3 w = (V3(1, 1, 1).normalized() * marg::kPi<double>).cast<float>();  // 180° in 1 s
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    marg::MargSample s = rec.samples[k];
    if (k > 1000 && k <= 1100) s.gyr += w;
    (void)p.step(s);
    if (k > 1100 + 500) {
      EXPECT_LT(marg_test::angle_deg(marg::to_float(p.fix.orientation()), rec.truth[k]), 2.0) << k;
    }
  }
  EXPECT_EQ(p.fix.counters().recoveries, p.flt.counters().recoveries);
  EXPECT_GE(p.fix.counters().recoveries, 1u);
}

TEST(AgofFixedRobust, ImuOnlyStartThenFieldAsTheFloatCore) {
  auto rec = marg_test::synthesise(slow_motion(40.0));
  Pair p(marg::AgofSettings::product_default_fixed(), kTimerTie | marg::flag::kRecovering);
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    marg::MargSample s = rec.samples[k];
    if (k < 1000) s.mag = marg::Vec3::Constant(std::numeric_limits<float>::quiet_NaN());
    (void)p.step(s);
    if (k >= 100 && k < 1000) {
      EXPECT_TRUE(p.fix.diagnostics().flags & marg::flag::kImuOnly) << k;
    }
  }
  EXPECT_FALSE(p.fix.diagnostics().flags & marg::flag::kImuOnly);
  EXPECT_LT(marg_test::angle_deg(marg::to_float(p.fix.orientation()), rec.truth.back()), 2.0);
  EXPECT_EQ(p.fix.counters().imu_only, p.flt.counters().imu_only);
}

TEST(AgofFixedRobust, UseMagOffAsTheFloatCore) {
  auto s = marg::AgofSettings::product_default_fixed();
  s.use_mag = false;
  auto rec = marg_test::synthesise(slow_motion(20.0));
  Pair p(s, kTimerTie);
  for (const auto& m : rec.samples) (void)p.step(m);
  EXPECT_EQ(p.fix.counters().imu_only, p.fix.counters().advanced);
  EXPECT_LT(p.worst, 0.5);
}

TEST(AgofFixedRobust, JitteredMicrosecondStampsReuseTheirConstants) {
  // A 416 Hz chip stamped in whole µs: Δt alternates 2403/2404 µs.
  auto f = marg::make_agof_fixed(marg::AgofSettings::product_default_fixed());
  marg::MargSample m;
  m.acc = marg::Vec3(0, 0, 9.81f);
  m.mag = marg::Vec3(20, 0, -45);
  std::int64_t t = 0;
  for (int k = 0; k < 5000; ++k) {
    m.t_us = t;
    t += (k % 3 == 0) ? 2404 : 2403;
    (void)f.update(marg::to_fixed(m));
  }
  EXPECT_EQ(f.dt_recomputations(), 2u);
  // A third value evicts the older slot only.
  m.t_us = t + 2500;
  (void)f.update(marg::to_fixed(m));
  EXPECT_EQ(f.dt_recomputations(), 3u);
}

}  // namespace
