// Magnetometer ellipsoid fit on synthetic data with known hard and soft iron.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "calib/mag.hpp"
#include "synth.hpp"

using namespace calib_test;

namespace {

calib_test::Errors issue_errors() {
  Errors e;
  // symmetric soft iron with 0.9..1.1 scales and ±0.05 off-diagonals; hard iron (25, −40, 15)
  const double A[3][3] = {{1.08, 0.05, -0.03}, {0.05, 0.92, 0.04}, {-0.03, 0.04, 1.02}};
  std::memcpy(e.A, A, sizeof A);
  e.b[0] = 25.0; e.b[1] = -40.0; e.b[2] = 15.0;
  return e;
}

// S_true = c · A⁻¹ with det S = 1: compare S against A⁻¹ / det(A⁻¹)^(1/3).
void expected_soft_iron(const Errors& e, double (&S)[3][3]) {
  const double (&a)[3][3] = e.A;
  const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                     a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  double inv[3][3];
  inv[0][0] = (a[1][1] * a[2][2] - a[1][2] * a[2][1]) / det;
  inv[0][1] = (a[0][2] * a[2][1] - a[0][1] * a[2][2]) / det;
  inv[0][2] = (a[0][1] * a[1][2] - a[0][2] * a[1][1]) / det;
  inv[1][0] = (a[1][2] * a[2][0] - a[1][0] * a[2][2]) / det;
  inv[1][1] = (a[0][0] * a[2][2] - a[0][2] * a[2][0]) / det;
  inv[1][2] = (a[0][2] * a[1][0] - a[0][0] * a[1][2]) / det;
  inv[2][0] = (a[1][0] * a[2][1] - a[1][1] * a[2][0]) / det;
  inv[2][1] = (a[0][1] * a[2][0] - a[0][0] * a[2][1]) / det;
  inv[2][2] = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) / det;
  const double c = std::cbrt(det);  // det(A⁻¹) = 1/det → scale by det^(1/3)
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) S[i][j] = inv[i][j] * c;
}

// Feeds n samples of random orientations (optionally only those whose sensor-frame field has
// a non-negative component along +z) with Gaussian noise.
void feed(calib::MagCalibrator& cal, const Errors& e, int n, double noise_uT, unsigned seed,
          bool half = false) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nz(0.0, noise_uT);
  for (int k = 0; k < n; ++k) {
    const Rot r = random_rot(rng);
    calib::V3 m = r.to_sensor(kField);
    if (half && m[2] < 0.0f) continue;
    for (int i = 0; i < 3; ++i) m[i] += static_cast<float>(nz(rng));
    const calib::V3 a = r.to_sensor(kGravity);
    cal.add(distort(m, e), &a);
  }
}

}  // namespace

TEST(MagFit, RecoversHardAndSoftIronWithinTheIssueBounds) {
  const Errors e = issue_errors();
  calib::MagCalibrator cal;
  feed(cal, e, 4000, 0.3, 1);
  EXPECT_GT(cal.coverage(), 0.95f);
  const calib::MagResult r = cal.fit();
  char text[160];
  calib::describe(r, cal.settings(), text, sizeof text);
  ASSERT_TRUE(r.ok()) << text;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.hard_iron_uT[i], e.b[i], 0.5) << "axis " << i;
  double S[3][3];
  expected_soft_iron(e, S);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(r.soft_iron[3 * i + j], S[i][j], 0.01) << i << j;
  EXPECT_LT(r.residual_after_uT, 0.6f);
  EXPECT_GT(r.residual_before_uT, 5.0f);
  EXPECT_LT(r.spread_after, r.spread_before);
  const double field = std::sqrt(kField[0] * kField[0] + kField[2] * kField[2]);
  EXPECT_NEAR(r.field_uT, field, 0.05 * field);
  EXPECT_GT(r.dip_points, 20);
  EXPECT_NEAR(r.dip_deg, std::atan2(44.0, 20.0) * 57.29578, 0.5);
  EXPECT_EQ(r.missing, 0u);
}

TEST(MagFit, HalfCoveredTumbleIsRefusedNamingTheMissingDirections) {
  const Errors e = issue_errors();
  calib::MagCalibrator cal;
  feed(cal, e, 4000, 0.3, 2, /*half=*/true);
  const calib::MagResult r = cal.fit();
  EXPECT_EQ(r.refusal, calib::MagRefusal::UnderCovered);
  EXPECT_TRUE(r.missing & (1u << calib::kNegZ));
  char text[160];
  calib::describe(r, cal.settings(), text, sizeof text);
  EXPECT_NE(std::strstr(text, "under-covered"), nullptr) << text;
  EXPECT_NE(std::strstr(text, "-z"), nullptr) << text;
  // the running view (what the user sees while turning) says the same
  EXPECT_TRUE(cal.missing() & (1u << calib::kNegZ));
}

TEST(MagFit, TooFewPointsAndImplausibleField) {
  calib::MagCalibrator cal;
  const calib::V3 m{{10.0f, 0.0f, 0.0f}};
  for (int k = 0; k < 100; ++k) cal.add(m);
  EXPECT_EQ(cal.fit().refusal, calib::MagRefusal::TooFewPoints);

  // A 120 µT field (a magnet on the desk) is refused as implausible.
  Errors e;
  calib::MagCalibrator big;
  std::mt19937 rng(3);
  for (int k = 0; k < 3000; ++k) {
    calib::V3 v = random_rot(rng).to_sensor(kField);
    for (float& x : v.v) x *= 2.5f;
    big.add(v);
  }
  const calib::MagResult r = big.fit();
  EXPECT_EQ(r.refusal, calib::MagRefusal::FieldImplausible);
  EXPECT_NEAR(r.field_uT, 120.8f, 1.0f);
}

TEST(MagFit, NonFiniteAndAbsurdSamplesAreCountedNotStored) {
  calib::MagCalibrator cal;
  cal.add(calib::V3{{NAN, 0.0f, 0.0f}});
  cal.add(calib::V3{{0.0f, INFINITY, 0.0f}});
  cal.add(calib::V3{{1e6f, 0.0f, 0.0f}});
  EXPECT_EQ(cal.ignored(), 3u);
  EXPECT_EQ(cal.samples(), 0u);
  EXPECT_EQ(cal.points(), 0);
}

TEST(MagFit, OutliersFromADisturbanceAreDropped) {
  const Errors e = issue_errors();
  calib::MagCalibrator cal;
  feed(cal, e, 3000, 0.3, 4);
  // a burst of disturbed samples (a steel object passing by): +30 µT on x
  std::mt19937 rng(5);
  for (int k = 0; k < 40; ++k) {
    calib::V3 m = random_rot(rng).to_sensor(kField);
    m[0] += 30.0f;
    cal.add(distort(m, e));
  }
  const calib::MagResult r = cal.fit();
  ASSERT_TRUE(r.ok());
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.hard_iron_uT[i], e.b[i], 0.5);
}

namespace {

// Bitwise equality of two floats (so that NaN == NaN and −0 ≠ +0 would both show).
bool same(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same(const calib::MagResult& a, const calib::MagResult& b) {
  EXPECT_EQ(a.refusal, b.refusal);
  EXPECT_EQ(a.refusals, b.refusals);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(same(a.hard_iron_uT[i], b.hard_iron_uT[i])) << i;
  for (int i = 0; i < 9; ++i) EXPECT_TRUE(same(a.soft_iron[i], b.soft_iron[i])) << i;
  const float fa[] = {a.field_uT, a.coverage, a.residual_before_uT, a.residual_after_uT, a.spread_before,
                      a.spread_after, a.dip_deg, a.dip_spread_deg, a.condition, a.axis_ratio};
  const float fb[] = {b.field_uT, b.coverage, b.residual_before_uT, b.residual_after_uT, b.spread_before,
                      b.spread_after, b.dip_deg, b.dip_spread_deg, b.condition, b.axis_ratio};
  for (int i = 0; i < 10; ++i) EXPECT_TRUE(same(fa[i], fb[i])) << "figure " << i;
  EXPECT_EQ(a.missing, b.missing);
  EXPECT_EQ(a.dip_points, b.dip_points);
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.outliers, b.outliers);
  EXPECT_EQ(a.from_sums, b.from_sums);
  EXPECT_EQ(a.sum_samples, b.sum_samples);
}

}  // namespace

// The node keeps the fit's temporaries in its own MagFitWork (not on the stack) and never
// clears it: whatever it holds, the result is the same, bit for bit, and the calibrator is
// not changed (a second fit gives the same again).
TEST(MagFit, TheWorkspaceNeedsNoInitialisationAndIsReusable) {
  const Errors e = issue_errors();
  for (int variant = 0; variant < 3; ++variant) {
    calib::MagCalibrator cal;
    feed(cal, e, variant == 1 ? 300 : 3000, variant == 2 ? 2.0 : 0.3, 40 + variant);
    std::mt19937 rng(6);
    for (int k = 0; k < 30; ++k) {  // disturbed samples: the outlier pass runs
      calib::V3 m = random_rot(rng).to_sensor(kField);
      m[0] += 30.0f;
      cal.add(distort(m, e));
    }
    calib::MagFitWork w1, w2;
    std::memset(static_cast<void*>(&w1), 0xff, sizeof w1);  // NaNs everywhere
    std::memset(static_cast<void*>(&w2), 0x00, sizeof w2);
    const calib::MagResult a = cal.fit(w1), b = cal.fit(w2), c = cal.fit(w1), d = cal.fit();
    expect_same(a, b);
    expect_same(a, c);
    expect_same(a, d);
    EXPECT_GT(a.points, 40u) << variant;
  }
}

// The node runs the fit in slices (fit_begin, then fit_step once per sample): the result is
// the one-shot fit's, bit for bit, whatever the slices' budget, on streams that take every
// path (outlier pass, whole-stream sums accepted and not, refusals before and after the solve).
TEST(MagFit, TheFitInSlicesEqualsTheOneShotFitBitForBit) {
  const Errors e = issue_errors();
  for (int variant = 0; variant < 5; ++variant) {
    calib::MagCalibrator cal;
    const int n = variant == 1 ? 300 : (variant == 3 ? 30 : 3000);
    feed(cal, e, n, variant == 2 ? 2.0 : 0.3, 70 + variant, variant == 4);
    std::mt19937 rng(8);
    for (int k = 0; variant == 0 && k < 30; ++k) {  // disturbed samples: the outlier pass runs
      calib::V3 m = random_rot(rng).to_sensor(kField);
      m[0] += 30.0f;
      cal.add(distort(m, e));
    }
    const calib::MagResult one = cal.fit();
    for (const std::uint32_t budget : {1u, 7u, 150u, 1000u}) {
      calib::MagFitWork w;
      std::memset(static_cast<void*>(&w), 0xff, sizeof w);
      cal.fit_begin(w);
      int calls = 1;
      while (!cal.fit_step(w, budget)) ++calls;
      expect_same(one, w.r);
      EXPECT_TRUE(calib::MagCalibrator::fit_done(w));
      EXPECT_TRUE(cal.fit_step(w, budget)) << "a finished fit stays finished";
      if (budget == 1 && variant < 3) {
        EXPECT_GT(calls, 500) << "one item per call: the fit is many items";
      }
    }
    if (variant == 3) {
      EXPECT_EQ(one.refusal, calib::MagRefusal::TooFewPoints);
    }
    if (variant == 4) {
      EXPECT_EQ(one.refusal, calib::MagRefusal::UnderCovered);
    }
    if (variant == 0) {
      EXPECT_GT(one.outliers, 0u);
    }
  }
}

// The accumulator's re-centring (a sphere fit over the held points, then the points re-binned
// about the new centre) runs in slices of kRecentreItemsPerSample items over the samples after
// the one that starts it, so no add() call does the whole of it: each re-centring ends within
// (80 points + the solve + 2 look-ups per held point) / items samples, they keep coming while
// points are added, and the running centre ends at the hard iron (the sphere fit's centre).
TEST(MagFit, TheReCentringRunsInSlicesOverTheNextSamples) {
  const Errors e = issue_errors();
  calib::MagCalibrator cal;
  std::mt19937 rng(12);
  int started = 0, run = 0, longest = 0;
  for (int k = 0; k < 3000; ++k) {
    const Rot r = random_rot(rng);
    const calib::V3 a = r.to_sensor(kGravity);
    const bool before = cal.recentring();
    cal.add(distort(r.to_sensor(kField), e), &a);
    if (cal.recentring()) {
      if (!before) ++started;
      ++run;
      longest = run > longest ? run : longest;
    } else {
      run = 0;
    }
  }
  const int bound = static_cast<int>((calib::SphereBins::kBins + calib::MagCalibrator::kRecentreSolveItems +
                                      2 * calib::SphereBins::kBins) / calib::MagCalibrator::kRecentreItemsPerSample);
  EXPECT_GE(started, 5);
  EXPECT_GT(longest, 1) << "a re-centring spans samples";
  EXPECT_LE(longest, bound);
  // (the centre is the last solved sphere's, a re-binning under way or not)
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(cal.running_centre()[i], e.b[i], 1.0) << "axis " << i;
  EXPECT_GT(cal.coverage(), 0.9f);
}

// SphereBins::cap() is a table (the trigonometry of 480 bin centres was most of a coverage
// check on an M0): it must hold what the centres give, and each cap must be a real one.
TEST(SphereBins, CapTableIsTheCentresWithin45Degrees) {
  for (int d = 0; d < calib::kDirections; ++d) {
    std::uint32_t table[3], computed[3];
    calib::SphereBins::cap(d, table);
    calib::SphereBins::cap_from_centres(d, computed);
    calib::BinSet set;
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(table[i], computed[i]) << "direction " << d << " word " << i;
      set.w[i] = table[i];
    }
    EXPECT_GE(set.count(), 10) << d;
    EXPECT_LE(set.count(), 14) << d;
  }
}
