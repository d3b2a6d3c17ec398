// The integer helpers of the fixed-point core (marg/fixed_math.hpp), the boundary
// converters' rounding, and the Gauss–Newton direction against a double-precision 4×4 solve.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>

#include "marg/agof.hpp"
#include "marg/agof_fixed.hpp"
#include "marg/fixed_boundary.hpp"
#include "marg/fixed_math.hpp"

namespace {
namespace fx = marg::fx;
using fx::i32;
using fx::i64;
using fx::u64;
__extension__ typedef unsigned __int128 u128;

TEST(FixedMath, IsqrtIsExactFloorAndNearest) {
  const auto check = [](u64 x) {
    const u64 r = fx::isqrt64(x, false);
    ASSERT_LE(static_cast<u128>(r) * r, x) << x;
    ASSERT_GT(static_cast<u128>(r + 1) * (r + 1), x) << x;
    const u64 n = fx::isqrt64(x, true);
    // The word-wise isqrt64 gives the digit-by-digit method's result.
    ASSERT_EQ(r, fx::isqrt_digits<u64>(x, false)) << x;
    ASSERT_EQ(n, fx::isqrt_digits<u64>(x, true)) << x;
    // nearest: |n − √x| ≤ ½  ⇔  (n − ½)² ≤ x ≤ (n + ½)², i.e. n² − n < x + ... in integers:
    const u128 n2 = static_cast<u128>(n) * n;
    ASSERT_TRUE(n2 <= static_cast<u128>(x) + n && (n == 0 || n2 - n <= x)) << x;
  };
  for (u64 x : {u64{0}, u64{1}, u64{2}, u64{3}, u64{4}, u64{15}, u64{16}, u64{17},
                std::numeric_limits<u64>::max(), (u64{1} << 62), (u64{1} << 62) - 1, (u64{1} << 32),
                (u64{1} << 32) - 1, (u64{1} << 60), (u64{1} << 60) + (u64{1} << 30),
                u64{4294967295u} * u64{4294967295u}})
    check(x);
  std::mt19937_64 rng(7);
  for (int i = 0; i < 20000; ++i) {
    const u64 x = rng() >> (rng() % 64);
    check(x);
    const u64 r = x >> 32;
    check(r * r);
    if (r > 0) check(r * r - 1);
  }
}

TEST(FixedMath, SplitMultiplyIsExact) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<i32> a(fx::kI32Min, fx::kI32Max);
  std::uniform_int_distribution<i32> b(-32768, 32768);
  for (i32 x : {fx::kI32Min, fx::kI32Max, 0, -1, 1, 65535, -65536})
    for (i32 y : {-32768, 32768, 0, 1, -1, 12345})
      EXPECT_EQ(fx::mul32x16_split(x, y), static_cast<i64>(x) * y) << x << " " << y;
  for (int i = 0; i < 200000; ++i) {
    const i32 x = a(rng), y = b(rng);
    ASSERT_EQ(fx::mul32x16_split(x, y), static_cast<i64>(x) * y);
    ASSERT_EQ(fx::mul32x16(x, y), static_cast<i64>(x) * y);
  }
}

// The ARMv6-M forms of the 32×32 → 64 product and square (four and three 16×16 products),
// and the 32-bit-halves rounding shift, against plain 64-bit arithmetic.
TEST(FixedMath, SplitWideProductsAndHalvesShiftAreExact) {
  std::mt19937 rng(4);
  std::uniform_int_distribution<i32> a(fx::kI32Min, fx::kI32Max);
  const i32 edge[] = {fx::kI32Min, fx::kI32Max, 0, -1, 1, 65535, -65536, 65536, -65535, 32768, -32768};
  for (i32 x : edge) {
    EXPECT_EQ(fx::sq64_split(x), static_cast<i64>(x) * x) << x;
    for (i32 y : edge) EXPECT_EQ(fx::mul64_split(x, y), static_cast<i64>(x) * y) << x << " " << y;
  }
  for (int i = 0; i < 200000; ++i) {
    const i32 x = a(rng), y = a(rng);
    ASSERT_EQ(fx::mul64_split(x, y), static_cast<i64>(x) * y) << x << " " << y;
    ASSERT_EQ(fx::sq64_split(x), static_cast<i64>(x) * x) << x;
    // rshr64_to32 wherever the result fits 31 bits: v = x·2^k with shifts around k.
    const int k = static_cast<int>(static_cast<unsigned>(y) % 33u);
    const i64 v = fx::shl64(x, k) >> 1;
    for (int s = k; s <= k + 2 && s <= 63; ++s)
      if (s >= 1) {
        ASSERT_EQ(fx::rshr64_to32(v, s), fx::rshr64(v, s)) << v << " " << s;
      }
  }
}

TEST(FixedMath, RoundingShiftsAndSaturation) {
  EXPECT_EQ(fx::rshr64(5, 1), 3);    // 2.5 → 3
  EXPECT_EQ(fx::rshr64(-5, 1), -2);  // −2.5 → −2 (ties toward +∞)
  EXPECT_EQ(fx::rshr64(-6, 1), -3);
  EXPECT_EQ(fx::rshr64(3, 0), 3);
  EXPECT_EQ(fx::rshr64(-3, -2), -12);  // negative shift: exact left shift
  EXPECT_EQ(fx::sat32(i64{1} << 40), fx::kI32Max);
  EXPECT_EQ(fx::sat32(-(i64{1} << 40)), fx::kI32Min);
  EXPECT_EQ(fx::add_sat(fx::kI32Max, 1), fx::kI32Max);
  EXPECT_EQ(fx::sub_sat(fx::kI32Min, 1), fx::kI32Min);
  EXPECT_EQ(fx::div_round(7, 2), 4);
  EXPECT_EQ(fx::div_round(-7, 2), -4);
  EXPECT_EQ(fx::div_round(-5, 3), -2);
  EXPECT_EQ(fx::bit_length(0), 0);
  EXPECT_EQ(fx::bit_length(1), 1);
  EXPECT_EQ(fx::bit_length(u64{1} << 63), 64);
  EXPECT_EQ(fx::uabs32(fx::kI32Min), 2147483648u);
}

TEST(FixedMath, UnitVectorsAreAccurate) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < 20000; ++i) {
    const double scale = std::ldexp(1.0, static_cast<int>(rng() % 50));
    Eigen::Vector4d v;
    for (int k = 0; k < 4; ++k) v[k] = n(rng);
    const i64 vi[4] = {std::llround(v[0] * scale), std::llround(v[1] * scale), std::llround(v[2] * scale),
                       std::llround(v[3] * scale)};
    if (vi[0] == 0 && vi[1] == 0 && vi[2] == 0 && vi[3] == 0) continue;
    Eigen::Vector4d exact(static_cast<double>(vi[0]), static_cast<double>(vi[1]), static_cast<double>(vi[2]),
                          static_cast<double>(vi[3]));
    exact.normalize();
    i32 u15[4], u30[4];
    ASSERT_TRUE(fx::unit15(vi, u15));
    ASSERT_TRUE(fx::unit30<4>(vi, u30));
    for (int k = 0; k < 4; ++k) {
      EXPECT_NEAR(u15[k] / 32768.0, exact[k], 4.0 / 32768.0);
      EXPECT_NEAR(u30[k] / 1073741824.0, exact[k], 4.0 / 1073741824.0);
      ASSERT_LE(std::abs(u15[k]), 32768);
    }
  }
  const i64 zero[3] = {0, 0, 0};
  i32 out[3];
  EXPECT_FALSE(fx::unit15(zero, out));
  EXPECT_FALSE(fx::unit30<3>(zero, out));
  const i64 huge[3] = {i64{1} << 61, -(i64{1} << 61), 1};  // far beyond int32: still a unit vector
  ASSERT_TRUE(fx::unit30<3>(huge, out));
  EXPECT_NEAR(out[0] / 1073741824.0, std::sqrt(0.5), 1e-8);
}

TEST(FixedMath, CoefficientsKeepFifteenBits) {
  for (const double c : {1.0, 0.5, 0.00175, 3.5e-7, 1e-12, 0.0}) {
    const auto k = fx::Coef::from(std::llround(c * std::ldexp(1.0, 60)), 60);
    for (const i32 x : {1 << 30, -(1 << 29), 123456789, -7}) {
      const double expect = c * x;
      EXPECT_NEAR(static_cast<double>(k.mul(x)), expect, std::fabs(expect) * 7e-5 + 0.5 + 1e-9) << c << " " << x;
    }
  }
}

TEST(FixedBoundary, RoundingIsExactAndDeterministic) {
  namespace d = marg::fixed_boundary_detail;
  EXPECT_EQ(d::q32(1.0f, 16), 65536);
  EXPECT_EQ(d::q32(0.5f / 65536.0f, 16), 1);     // exactly half an LSB: away from zero
  EXPECT_EQ(d::q32(-0.5f / 65536.0f, 16), -1);
  EXPECT_EQ(d::q32(std::nextafter(0.5f, 0.0f) / 65536.0f, 16), 0);  // just below half
  EXPECT_EQ(d::q32(1e30f, 16), fx::kI32Max);      // saturates
  EXPECT_EQ(d::q32(-1e30f, 16), fx::kI32Min);
  EXPECT_EQ(d::q32(std::numeric_limits<float>::quiet_NaN(), 16), 0);
  static_assert(d::q32(9.81f, 16) == 642908, "constexpr, and the value it must have");
  // A raw-LSB scale: a ±2000 dps gyro (16.4 LSB per °/s), full scale in Q20 rad/s.
  constexpr double lsb = 1.0 / 16.4 * 3.14159265358979323846 / 180.0;
  constexpr marg::RawScale gs = marg::lsb_scale(lsb, marg::qfmt::kGyr);
  marg::RawMargSample raw;
  raw.gyr[0] = 32767;
  raw.gyr[1] = -32768;
  raw.gyr[2] = 1;
  const auto q = marg::sample_from_raw(raw, marg::RawScales{gs, marg::lsb_scale(1.0, 16), marg::lsb_scale(1.0, 16)});
  EXPECT_NEAR(q.gyr[0], 32767 * lsb * 1048576.0, 0.5001);
  EXPECT_NEAR(q.gyr[1], -32768 * lsb * 1048576.0, 0.5001);
  EXPECT_NEAR(q.gyr[2], lsb * 1048576.0, 0.5001);
}

// The per-sample converter works on the float's bits; it must give the double path's value.
TEST(FixedBoundary, BitsConverterEqualsTheDoublePath) {
  namespace d = marg::fixed_boundary_detail;
  std::mt19937 rng(11);
  std::uniform_int_distribution<std::uint32_t> bits;
  std::size_t n = 0;
  for (int q : {0, 15, 16, 20, 24, 29, 30, 31}) {
    for (int i = 0; i < 200000; ++i) {
      std::uint32_t b = bits(rng);
      if (i % 4 == 0) b = (b & 0x807FFFFFu) | (static_cast<std::uint32_t>(100 + i % 70) << 23);  // near the int32 range
      float x = 0.0f;
      std::memcpy(&x, &b, sizeof x);
      ASSERT_EQ(d::q32_bits(x, q), d::q32(x, q)) << "x " << x << " bits " << std::hex << b << " q " << std::dec << q;
      ++n;
    }
    for (float x : {0.0f, -0.0f, 0.5f, -0.5f, 1.5f, -1.5f, 2.5f, -2.5f, 1e-45f, -1e-45f, 65535.5f, -65536.0f,
                    2147483520.0f, -2147483648.0f, 3e38f, -3e38f, std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN()}) {
      for (float y : {x, std::ldexp(x, -q), std::ldexp(x, -q) * 1.0000001f})
        ASSERT_EQ(d::q32_bits(y, q), d::q32(y, q)) << "x " << y << " q " << q;
    }
  }
  std::printf("q32_bits == q32 on %zu random floats and the edge cases\n", n);
}

// A Gauss–Newton case as the core meets it: orientation, field reference and residuals, with
// the spec's 4×4 direction (JᵀJ + qqᵀ)⁻¹ Jᵀε solved in double as the reference.
struct GnCase {
  Eigen::Vector4d q;
  Eigen::Vector3d b;
  Eigen::Matrix<double, 6, 1> e;
  Eigen::Matrix4d H;
  Eigen::Vector4d rhs;
};

GnCase random_case(std::mt19937_64& rng, double cond_push, double e_scale) {
  std::normal_distribution<double> n(0, 1);
  GnCase c;
  // One draw per statement: argument evaluation order differs between compilers.
  for (int i = 0; i < 4; ++i) c.q[i] = n(rng);
  c.q.normalize();
  for (int i = 0; i < 3; ++i) c.b[i] = n(rng);
  c.b.normalize();
  c.b = (c.b + cond_push * Eigen::Vector3d(0, 0, -1)).normalized();  // toward gravity: ill-conditioned
  for (int i = 0; i < 6; ++i) c.e[i] = e_scale * n(rng);
  Eigen::Matrix<double, 6, 4> J;
  J << marg::Agof::jacobian(c.q.cast<float>(), marg::Vec3(0, 0, 1)).cast<double>(),
      marg::Agof::jacobian(c.q.cast<float>(), c.b.cast<float>()).cast<double>();
  c.H = J.transpose() * J + c.q * c.q.transpose();
  c.rhs = J.transpose() * c.e;
  return c;
}

i32 q15(double v) { return static_cast<i32>(std::lround(std::ldexp(v, 15))); }

/// Angle (rad) between the fixed core's direction q ⊗ z and the double solve (tangent: both
/// projected off q); the condition number of H in `cond`.
double gn_error(const GnCase& c, marg::AgofFixed::GnPath path, bool tangent, int& rc, double& cond) {
  const Eigen::Vector3d hg = marg::rotate_to_sensor<double>(c.q, Eigen::Vector3d(0, 0, 1));
  const Eigen::Vector3d hb = marg::rotate_to_sensor<double>(c.q, c.b);
  const double emax = c.e.cwiseAbs().maxCoeff();
  i32 hg15[3], hb15[3], b15[3], e15[6];
  for (int i = 0; i < 3; ++i) {
    hg15[i] = q15(hg[i]);
    hb15[i] = q15(hb[i]);
    b15[i] = q15(c.b[i]);
  }
  for (int i = 0; i < 6; ++i) e15[i] = static_cast<i32>(std::lround(c.e[i] / emax * 16384.0));
  i64 out[4];
  rc = marg::AgofFixed::gn_direction(hg15, hb15, b15, e15, tangent, out, path);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(c.H);
  cond = es.eigenvalues().maxCoeff() / es.eigenvalues().minCoeff();
  if (rc != 0) return -1;
  Eigen::Vector4d ref = c.H.llt().solve(c.rhs);
  if (tangent) ref -= c.q.dot(ref) * c.q;
  const Eigen::Vector4d z(static_cast<double>(out[0]), static_cast<double>(out[1]),
                          static_cast<double>(out[2]), static_cast<double>(out[3]));
  const Eigen::Vector4d got = marg::quat_mul<double>(c.q, z).normalized();
  return std::acos(std::min(1.0, got.dot(ref.normalized())));  // same sign required: det > 0
}

TEST(FixedGaussNewton, DirectionMatchesDoubleSolve) {
  std::mt19937_64 rng(5);
  using P = marg::AgofFixed::GnPath;
  // Worst error over the condition number: the inputs are 15-bit, so ~2^-15·cond is the floor.
  double worst[2][3] = {};  // [tangent][fast, precise, auto]
  double worst_ill = 0;
  for (int i = 0; i < 5000; ++i) {
    const GnCase c = random_case(rng, 0.0, i % 2 ? 0.05 : 0.005);
    for (int t = 0; t < 2; ++t) {
      const P paths[3] = {P::Fast, P::Precise, P::Auto};
      for (int p = 0; p < 3; ++p) {
        int rc = 0;
        double cond = 0;
        const double e = gn_error(c, paths[p], t == 1, rc, cond);
        ASSERT_EQ(rc, 0) << "case " << i << " cond " << cond;
        worst[t][p] = std::max(worst[t][p], e / cond);
      }
    }
    // Field nearly vertical (heading barely observable, cond up to ~1e5): Auto goes precise.
    const GnCase ill = random_case(rng, 30.0, 0.05);
    int rc = 0;
    double cond = 0;
    const double e = gn_error(ill, P::Auto, true, rc, cond);
    // Beyond cond ~2^15·8 the 15-bit inputs no longer resolve the weak direction at all.
    if (cond > 2.6e5) continue;
    ASSERT_EQ(rc, 0) << "cond " << cond;
    worst_ill = std::max(worst_ill, e / cond);
  }
  std::printf("GN direction error / cond vs double 4x4 solve (full | tangent step): fast %.2e | %.2e, "
              "precise %.2e | %.2e, auto %.2e | %.2e; ill-conditioned auto (tangent) %.2e\n",
              worst[0][0], worst[1][0], worst[0][1], worst[1][1], worst[0][2], worst[1][2], worst_ill);
  for (int t = 0; t < 2; ++t) {
    EXPECT_LT(worst[t][2], 1e-3);  // Auto: within a small multiple of the 15-bit input floor
    EXPECT_LT(worst[t][1], 1e-3);
    EXPECT_LT(worst[t][0], 3e-2);  // the fast path alone degrades with conditioning (hence Auto)
  }
  EXPECT_LT(worst_ill, 1e-3);
}

TEST(FixedGaussNewton, SingularAndZeroCases) {
  i64 out[4];
  const i32 up[3] = {0, 0, 32768};
  const i32 north[3] = {32768, 0, 0};
  const i32 e[6] = {100, -200, 0, 50, 300, -20};
  const i32 ez[6] = {};
  // A field along gravity: the heading is unobservable, the system singular.
  EXPECT_EQ(marg::AgofFixed::gn_direction(up, up, up, e, true, out), 1);
  EXPECT_EQ(marg::AgofFixed::gn_direction(up, up, up, e, false, out), 1);
  // Zero residual: no direction.
  EXPECT_EQ(marg::AgofFixed::gn_direction(up, north, north, ez, true, out), 2);
  // At identity with a horizontal field: T = diag(1, 2, 1), v = 0, a = ¼, so z_v ∝ T⁻¹ρ with
  // ρ = −(h_g × ε_g + h_b × ε_b).
  ASSERT_EQ(marg::AgofFixed::gn_direction(up, north, north, e, true, out), 0);
  const double rho[3] = {-(0 * 0 - 32768.0 * -200) - 0, -(32768.0 * 100 - 0) - (0 - 32768.0 * -20),
                         0 - (32768.0 * 300 - 0)};
  const double ref[3] = {rho[0] / 1, rho[1] / 2, rho[2] / 1};
  const double n_out = std::hypot(std::hypot(static_cast<double>(out[1]), static_cast<double>(out[2])), static_cast<double>(out[3]));
  const double n_ref = std::hypot(std::hypot(ref[0], ref[1]), ref[2]);
  EXPECT_EQ(out[0], 0);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(static_cast<double>(out[1 + i]) / n_out, ref[i] / n_ref, 1e-4) << i;
}

}  // namespace
