// The online magnetometer hard-iron estimate (marg/mag_offset.hpp) on synthetic data with
// exact truth: it converges to a known offset, stays at zero without one, follows a magnet
// taken off, ignores a still sensor and bad input; and the float AGOF core with the switch on.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "marg/agof.hpp"
#include "marg/fixed_boundary.hpp"
#include "marg/mag_offset.hpp"
#include "synthetic.hpp"

namespace {
using marg_test::SynthConfig;
using marg_test::V3;

// Turning about every axis (a person handling the sensor), 100 Hz, phone-grade noise.
SynthConfig turning(double duration_s) {
  SynthConfig c;
  c.duration_s = duration_s;
  c.q0 = marg::quat_from_axis_angle<double>(V3(0.3, -0.5, 0.8).normalized(), 0.7);
  c.omega = [](double t) {
    return V3(0.8 * std::sin(0.3 * t), 0.6 * std::cos(0.21 * t), 0.5 * std::sin(0.5 * t + 1.0));
  };
  c.gyro_noise = 0.002;
  c.acc_noise = 0.02;
  c.mag_noise = 0.3;
  return c;
}

// Feeds a recording to the estimator with `offset(t)` added to the magnetometer.
template <typename F>
void feed(marg::MagOffset& est, const marg_test::SynthRecord& rec, F offset) {
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    const auto& s = rec.samples[k];
    const float dt = k == 0 ? 0.0f : static_cast<float>(s.t_us - rec.samples[k - 1].t_us) * 1e-6f;
    est.update(s.gyr, dt, s.mag + offset(static_cast<double>(s.t_us) * 1e-6), true);
  }
}

const marg::Vec3 kOffset(30.0f, -20.0f, 40.0f);  // µT, an attached magnet

TEST(MagOffset, ConvergesToAKnownOffset) {
  const auto rec = marg_test::synthesise(turning(90.0));
  marg::MagOffset est;
  feed(est, rec, [](double) { return kOffset; });
  EXPECT_TRUE(est.locked());
  EXPECT_LT((est.offset() - kOffset).norm(), 1.0f) << est.offset().transpose();
  EXPECT_GT(est.counters().accepted, 10u);
  EXPECT_LE(est.residual_uT(), 1.0f);  // 0.3 µT noise: the pairs agree with the solution
}

TEST(MagOffset, StaysAtZeroWithoutAnOffset) {
  // A small residual gyro bias as well: the equations are then not exact, and the offset in use
  // must still not move (the solution stays below min_offset).
  auto cfg = turning(120.0);
  cfg.gyro_bias = V3(0.003, -0.002, 0.004);
  const auto rec = marg_test::synthesise(cfg);
  marg::MagOffset est;
  feed(est, rec, [](double) { return marg::Vec3::Zero(); });
  EXPECT_GT(est.counters().pairs, 100u);  // it did run
  EXPECT_GT(est.counters().below_min, 0u);
  EXPECT_EQ(est.offset(), marg::Vec3::Zero());
  EXPECT_LT(est.solution().norm(), 1e-6f);
}

TEST(MagOffset, FollowsAMagnetTakenOff) {
  const auto rec = marg_test::synthesise(turning(150.0));
  marg::MagOffset est;
  bool locked_at_60 = false;
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    const auto& s = rec.samples[k];
    const double t = static_cast<double>(s.t_us) * 1e-6;
    const float dt = k == 0 ? 0.0f : 0.01f;
    est.update(s.gyr, dt, s.mag + (t < 60.0 ? kOffset : marg::Vec3::Zero()), true);
    if (k + 1 < rec.samples.size() && t < 60.0 && static_cast<double>(rec.samples[k + 1].t_us) * 1e-6 >= 60.0) {
      locked_at_60 = (est.offset() - kOffset).norm() < 1.5f;
    }
  }
  EXPECT_TRUE(locked_at_60);
  EXPECT_GT(est.counters().restarts, 0u);
  EXPECT_LT(est.offset().norm(), 1.0f) << est.offset().transpose();
}

TEST(MagOffset, StillSensorNeverEstimates) {
  auto cfg = turning(60.0);
  cfg.omega = [](double) { return V3::Zero(); };
  const auto rec = marg_test::synthesise(cfg);
  marg::MagOffset est;
  feed(est, rec, [](double) { return kOffset; });
  EXPECT_FALSE(est.locked());
  EXPECT_EQ(est.counters().pairs, 0u);
  EXPECT_GT(est.counters().pairs_dropped, 0u);  // stretches restarted: never turned 20°
  EXPECT_EQ(est.offset(), marg::Vec3::Zero());
}

TEST(MagOffset, RotationAboutOneAxisIsRefusedAsIllConditioned) {
  // About one axis the offset's component along it cannot be seen: never accepted.
  auto cfg = turning(60.0);
  cfg.omega = [](double) { return V3(0.0, 0.0, 0.7); };
  const auto rec = marg_test::synthesise(cfg);
  marg::MagOffset est;
  feed(est, rec, [](double) { return kOffset; });
  EXPECT_GT(est.counters().pairs, 20u);
  EXPECT_EQ(est.counters().ill_conditioned, est.counters().solves);
  EXPECT_FALSE(est.locked());
  EXPECT_EQ(est.offset(), marg::Vec3::Zero());
}

TEST(MagOffset, NonFiniteAndBadStepsRestartTheStretchAndNeverPoison) {
  const auto rec = marg_test::synthesise(turning(90.0));
  marg::MagOffset est;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    marg::Vec3 gyr = rec.samples[k].gyr;
    marg::Vec3 mag = rec.samples[k].mag + kOffset;
    float dt = k == 0 ? 0.0f : 0.01f;
    bool usable = true;
    switch (k % 211) {
      case 7: gyr[1] = nan; break;
      case 50: mag[2] = inf; break;        // non-finite field, claimed usable
      case 90: dt = -0.01f; break;         // time going back
      case 130: dt = nan; break;
      case 170: mag = marg::Vec3(nan, nan, nan); usable = false; break;
      default: break;
    }
    est.update(gyr, dt, mag, usable);
    ASSERT_TRUE(est.offset().allFinite()) << k;
  }
  EXPECT_GT(est.counters().pairs_dropped, 10u);
  EXPECT_TRUE(est.locked());
  EXPECT_LT((est.offset() - kOffset).norm(), 1.5f) << est.offset().transpose();
}

TEST(MagOffset, OffsetInUseMovesAtTheBoundedRate) {
  const auto rec = marg_test::synthesise(turning(90.0));
  marg::MagOffsetSettings st;
  marg::MagOffset est(st);
  marg::Vec3 prev = est.offset();
  float max_step = 0.0f;
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    est.update(rec.samples[k].gyr, k == 0 ? 0.0f : 0.01f, rec.samples[k].mag + kOffset, true);
    max_step = std::max(max_step, (est.offset() - prev).norm());
    prev = est.offset();
  }
  EXPECT_LE(max_step, st.max_rate_uT_s * 0.01f * 1.0001f);
  EXPECT_GT(max_step, 0.0f);
}

// ---- in the float core ----------------------------------------------------------------------

marg::AgofSettings with_offset_estimate() {
  marg::AgofSettings s = marg::AgofSettings::product_default();
  s.mag_offset = true;
  return s;
}

double heading_rms_deg(const marg::AgofSettings& st, const marg_test::SynthRecord& rec, const marg::Vec3& off,
                       double from_s) {
  marg::Agof f(st);
  double se = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < rec.samples.size(); ++k) {
    marg::MargSample s = rec.samples[k];
    s.mag += off;
    (void)f.update(s);
    if (static_cast<double>(s.t_us) * 1e-6 >= from_s) {
      const double e = marg_test::angle_deg(f.orientation(), rec.truth[k]);
      se += e * e;
      ++n;
    }
  }
  return std::sqrt(se / n);
}

TEST(AgofMagOffset, AttachedMagnetBecomesACalibration) {
  const auto rec = marg_test::synthesise(turning(180.0));
  const double on = heading_rms_deg(with_offset_estimate(), rec, kOffset, 120.0);
  auto without = marg::AgofSettings::product_default();
  without.mag_offset = false;
  const double off = heading_rms_deg(without, rec, kOffset, 120.0);
  EXPECT_LT(on, 3.0);
  EXPECT_GT(off, 2.0 * on);  // without the estimate the offset is a disturbance
}

TEST(AgofMagOffset, WithoutAnOffsetTheSwitchChangesNothing) {
  auto cfg = turning(60.0);
  cfg.gyro_bias = V3(0.003, -0.002, 0.004);
  const auto rec = marg_test::synthesise(cfg);
  marg::Agof a(marg::AgofSettings::product_default()), b(with_offset_estimate());
  for (const auto& s : rec.samples) {
    ASSERT_EQ(a.update(s), b.update(s));
    ASSERT_EQ(a.orientation(), b.orientation());
  }
  EXPECT_GT(b.mag_offset().counters().pairs, 50u);
}

TEST(AgofMagOffset, FixedCoreRefusesIt) {
  marg::AgofSettings s = marg::AgofSettings::product_default_fixed();
  s.mag_offset = true;
  EXPECT_EQ(marg::to_fixed(s).unsupported, marg::unsupported::kMagOffset);
  s.mag_offset = false;
  EXPECT_EQ(marg::to_fixed(s).unsupported, 0u);
}

}  // namespace
