// AGOF fixed-point core: one update per sample, step for step the float core (agof.cpp), in
// integers only (no float or double anywhere in this file). Formats: agof_fixed.hpp and
// docs/fixed-point.md. Which products are 64-bit is said where they are (mul64).
#include "marg/agof_fixed.hpp"

namespace marg {
namespace {

using fx::Coef;
using fx::i32;
using fx::i64;
using fx::u32;
using fx::u64;
using fx::mul16;
using fx::mul32x16;
using fx::mul64;
using fx::rshr32;
using fx::rshr64;
using fx::sat32;

constexpr i64 kRestLpTauUs = 500000;     // the float core's kRestLpTau = 0.5 s
constexpr i64 kStartupLpTauUs = 300000;  // the float core's kStartupLpTau = 0.3 s
// TRIAD: heading undefined when |up × m̂| ≤ 1e-3 (float: wn > 1e-3), compared squared in
// Q60: round(1e-6 · 2^60).
constexpr i64 kTriadMinWestSqQ60 = 1152921504607LL;

/// R(q) from the Q15 components of a unit quaternion: Q30 entries (|R_ij| ≤ |q|²), and the
/// same rounded to Q15 for the 16×16 products that rotate vectors.
struct Rot {
  i32 r30[9];
  i32 r15[9];
};

void q15_of(const QuatQ30& q, i32 (&q15)[4]) {
  for (int i = 0; i < 4; ++i) q15[i] = rshr32(q.c[i], 15);
}

void rotation(const i32 (&q)[4], Rot& r) {
  // Products in Q29 (int32; halved so that 2·(yy + zz) stays below 2^31), entries in Q29.
  const auto p = [&q](int a, int b) { return static_cast<i32>(rshr64(mul16(q[a], q[b]), 1)); };
  const i32 xx = p(1, 1), yy = p(2, 2), zz = p(3, 3), xy = p(1, 2), xz = p(1, 3), yz = p(2, 3);
  const i32 wx = p(0, 1), wy = p(0, 2), wz = p(0, 3);
  const i32 half = fx::kOneQ30 / 2;
  const i32 e[9] = {half - 2 * (yy + zz), 2 * (xy - wz),        2 * (xz + wy),
                    2 * (xy + wz),        half - 2 * (xx + zz), 2 * (yz - wx),
                    2 * (xz - wy),        2 * (yz + wx),        half - 2 * (xx + yy)};
  for (int i = 0; i < 9; ++i) {
    r.r30[i] = static_cast<i32>(fx::shl64(e[i], 1));
    r.r15[i] = rshr32(e[i], 14);
  }
}

/// R(q) v for a Q15 unit v, Q30 result: 16×16 products, exact int64 sums (the earth-frame field
/// direction for the reference and the adaptive vector).
void rotate_q15(const Rot& r, const i32 (&v)[3], i64 (&out)[3]) {
  for (int i = 0; i < 3; ++i)
    out[i] = static_cast<i64>(mul16(r.r15[3 * i], v[0])) + mul16(r.r15[3 * i + 1], v[1]) + mul16(r.r15[3 * i + 2], v[2]);
}

/// h(q, d) = R(q)ᵀ d for a Q15 unit d, Q30 result (the float core's predict()).
void predict(const Rot& r, const i32 (&d15)[3], i64 (&h)[3]) {
  for (int i = 0; i < 3; ++i)
    h[i] = static_cast<i64>(mul16(r.r15[i], d15[0])) + mul16(r.r15[3 + i], d15[1]) +
           mul16(r.r15[6 + i], d15[2]);
}

/// |v|, same units as v, exact to the rounding (64-bit squares: initialisation and the
/// re-learning of the field reference).
i64 norm3(const i32 (&v)[3]) {
  u64 s = 0;
  for (int i = 0; i < 3; ++i) s += static_cast<u64>(mul64(v[i], v[i]));  // < 3·2^62
  return static_cast<i64>(fx::isqrt64(s));
}

/// |v| to 2^-16 relative, from a 15-bit block mantissa and a 32-bit square root: for the
/// per-sample diagnostics (the gate decisions use norm_within(), which is exact).
i64 norm3_fast(const i32 (&v)[3]) {
  i32 w[3];
  int sh = 0;
  if (!fx::block_bits32<3>(v, w, sh, 15)) return 0;
  u32 s = 0;
  for (int i = 0; i < 3; ++i) s += static_cast<u32>(mul16(w[i], w[i]));  // ≤ 3·2^30
  return rshr64(static_cast<i64>(fx::isqrt32(s)), -sh);
}

/// ||v| − c| ≤ gate, decided exactly on the squares (no square root): (c − gate)² ≤ |v|² ≤
/// (c + gate)², all in the units of v squared.
bool norm_within(const i32 (&v)[3], i32 c, i32 gate) {
  u64 s = 0;
  for (int i = 0; i < 3; ++i) s += static_cast<u64>(fx::sq64(v[i]));
  const i64 lo = static_cast<i64>(c) - gate, hi = static_cast<i64>(c) + gate;
  if (hi <= 0) return false;
  const u64 hi2 = hi > fx::kI32Max ? ~static_cast<u64>(0) : static_cast<u64>(mul64(static_cast<i32>(hi), static_cast<i32>(hi)));
  const u64 lo2 = lo <= 0 ? 0 : static_cast<u64>(mul64(static_cast<i32>(lo), static_cast<i32>(lo)));
  return s >= lo2 && s <= hi2;
}

/// |v|² < thr² without 64-bit products: any component ≥ thr decides at once, otherwise
/// all are reduced to the threshold's top 15 bits (relative resolution 2^-15).
bool sq_norm_less(const i32 (&v)[3], i32 thr) {
  if (thr <= 0) return false;
  const u32 t = static_cast<u32>(thr);
  u32 a[3];
  for (int i = 0; i < 3; ++i) {
    a[i] = fx::uabs32(v[i]);
    if (a[i] >= t) return false;
  }
  const int drop = fx::bit_length(t) > 15 ? fx::bit_length(t) - 15 : 0;
  const u32 half = drop > 0 ? (1u << (drop - 1)) : 0u;
  const u32 tr = (t + half) >> drop;  // ≤ 2^15
  u64 s = 0;
  for (int i = 0; i < 3; ++i) {
    const u32 x = (a[i] + half) >> drop;
    s += static_cast<u64>(x * x);
  }
  return s < static_cast<u64>(tr * tr);
}

bool all_zero(const i32 (&v)[3]) { return v[0] == 0 && v[1] == 0 && v[2] == 0; }

/// q + q ⊗ t (Q30 q, Q29 t = [t₀, θ]), Q30 result in int64. The gyro integration keeps
/// 30-bit operands on both sides: 12 64-bit products for a pure t, 16 otherwise (a 15-bit θ
/// mantissa would make a ~2^-16 scale-factor error per step, which adds up over many turns).
void quat_step(const QuatQ30& q, const i32 (&t)[4], i64 (&o)[4]) {
  const i32 w = q.c[0], x = q.c[1], y = q.c[2], z = q.c[3];
  const i32 tx = t[1], ty = t[2], tz = t[3];
  i64 inc[4] = {-mul64(x, tx) - mul64(y, ty) - mul64(z, tz),
                mul64(w, tx) + mul64(y, tz) - mul64(z, ty),
                mul64(w, ty) - mul64(x, tz) + mul64(z, tx),
                mul64(w, tz) + mul64(x, ty) - mul64(y, tx)};
  if (t[0] != 0)
    for (int i = 0; i < 4; ++i) inc[i] += mul64(q.c[i], t[0]);
  for (int i = 0; i < 4; ++i) o[i] = static_cast<i64>(q.c[i]) + rshr64(inc[i], qfmt::kTheta);
}

/// A vector of the strapdown-frame low-pass, in the sensor frame, carried into the next
/// sample's sensor frame (the float core's formula): with Δq ∝ [1, θ] (θ Q29),
///   v ← v − r (p − θ × p),  p = θ × v,  r = 2 / (1 + |θ|²).
/// θ enters as a 15-bit block mantissa (the exact mul32x16 products with the Q20 vector),
/// r as a series in |θ|² (below 2^-8; above, one division).
void advance_lp(const i32 (&th)[3], i32 (&v)[3]) {
  i32 t[3];
  int sh = 0;
  if (!fx::block_bits32<3>(th, t, sh, 15)) return;  // no rotation
  const int back = 29 - sh;                           // θ = t · 2^(sh − 29); ≥ 13
  // |θ| < 2^-2 (sh ≤ 12): |p| < 2^29, so the narrowing can go through the 32-bit halves
  // (rshr64_to32, same bits); otherwise the saturating 64-bit form.
  const bool small = sh <= 12;
  const auto narrow = [back, small](i64 x) { return small ? fx::rshr64_to32(x, back) : rshr32(x, back); };
  const auto cross = [&t, &narrow](const i32 (&a)[3], i32 (&o)[3]) {
    o[0] = narrow(fx::mul32x16(a[2], t[1]) - fx::mul32x16(a[1], t[2]));
    o[1] = narrow(fx::mul32x16(a[0], t[2]) - fx::mul32x16(a[2], t[0]));
    o[2] = narrow(fx::mul32x16(a[1], t[0]) - fx::mul32x16(a[0], t[1]));
  };
  i32 p[3], p2[3];
  cross(v, p);
  cross(p, p2);
  const u32 t2 = static_cast<u32>(mul16(t[0], t[0])) + static_cast<u32>(mul16(t[1], t[1])) +
                 static_cast<u32>(mul16(t[2], t[2]));  // |θ|² · 2^(58 − 2 sh), ≤ 3·2^30
  const i64 t2q = rshr64(static_cast<i64>(t2), 28 - 2 * sh);  // Q30
  i32 r29;  // 2/(1 + |θ|²) in Q29 = 1/(1 + |θ|²) in Q30
  if (t2q < (static_cast<i64>(1) << 22)) {
    const i32 x = static_cast<i32>(t2q);
    const i32 x2 = static_cast<i32>(rshr64(mul64(x, x), 30));
    const i32 x3 = static_cast<i32>(rshr64(mul64(x2, x), 30));
    r29 = fx::kOneQ30 - x + x2 - x3;  // error below 2^-31
  } else {
    r29 = sat32(fx::div_round(static_cast<i64>(1) << 60, (static_cast<i64>(1) << 30) + t2q));
  }
  for (int i = 0; i < 3; ++i) v[i] = fx::sub_sat(v[i], rshr32(mul64(fx::sub_sat(p[i], p2[i]), r29), 29));
}

bool normalise_into(const i64 (&v)[4], QuatQ30& q) {
  i32 out[4];
  if (!fx::renorm30<4>(v, out)) return false;
  for (int i = 0; i < 4; ++i) q.c[i] = out[i];
  return true;
}

/// The float core's triad_nwu(): gravity primary, NWU; Shepperd's method for the quaternion.
/// Q30 throughout with 64-bit products (runs once, at initialisation).
bool triad_q30(const i32 (&acc)[3], const i32 (&mag)[3], QuatQ30& q) {
  const i64 a64[3] = {acc[0], acc[1], acc[2]};
  const i64 m64[3] = {mag[0], mag[1], mag[2]};
  i32 up[3], mu[3];
  if (!fx::unit30<3>(a64, up) || !fx::unit30<3>(m64, mu)) return false;
  const auto cross = [](const i32 (&a)[3], const i32 (&b)[3], i64 (&o)[3]) {
    o[0] = rshr64(mul64(a[1], b[2]) - mul64(a[2], b[1]), 30);
    o[1] = rshr64(mul64(a[2], b[0]) - mul64(a[0], b[2]), 30);
    o[2] = rshr64(mul64(a[0], b[1]) - mul64(a[1], b[0]), 30);
  };
  i64 w64[3];
  cross(up, mu, w64);
  u64 wn2 = 0;
  for (int i = 0; i < 3; ++i) wn2 += static_cast<u64>(w64[i] * w64[i]);  // |w64| ≤ 2^30
  if (!(wn2 > static_cast<u64>(kTriadMinWestSqQ60))) return false;
  i32 west[3];
  if (!fx::unit30<3>(w64, west)) return false;
  i64 n64[3];
  cross(west, up, n64);
  // Rows: earth axes (north, west, up) in sensor coordinates, Q30.
  const i64 r[3][3] = {{n64[0], n64[1], n64[2]},
                       {west[0], west[1], west[2]},
                       {up[0], up[1], up[2]}};
  const i64 one = fx::kOneQ30;
  const i64 tr = r[0][0] + r[1][1] + r[2][2];
  const auto two_sqrt = [](i64 x_q30) {  // 2·√x, Q30 in and out (x ≥ 0)
    return 2 * static_cast<i64>(fx::isqrt64(static_cast<u64>(x_q30 > 0 ? x_q30 : 0) << 30));
  };
  const auto div = [](i64 num_q30, i64 s_q30) { return fx::div_round(fx::shl64(num_q30, 30), s_q30); };
  i64 qq[4];
  if (tr > r[0][0] && tr > r[1][1] && tr > r[2][2]) {
    const i64 s = two_sqrt(one + tr);
    qq[0] = s / 4;
    qq[1] = div(r[2][1] - r[1][2], s);
    qq[2] = div(r[0][2] - r[2][0], s);
    qq[3] = div(r[1][0] - r[0][1], s);
  } else if (r[0][0] > r[1][1] && r[0][0] > r[2][2]) {
    const i64 s = two_sqrt(one + r[0][0] - r[1][1] - r[2][2]);
    qq[0] = div(r[2][1] - r[1][2], s);
    qq[1] = s / 4;
    qq[2] = div(r[0][1] + r[1][0], s);
    qq[3] = div(r[0][2] + r[2][0], s);
  } else if (r[1][1] > r[2][2]) {
    const i64 s = two_sqrt(one + r[1][1] - r[0][0] - r[2][2]);
    qq[0] = div(r[0][2] - r[2][0], s);
    qq[1] = div(r[0][1] + r[1][0], s);
    qq[2] = s / 4;
    qq[3] = div(r[1][2] + r[2][1], s);
  } else {
    const i64 s = two_sqrt(one + r[2][2] - r[0][0] - r[1][1]);
    qq[0] = div(r[1][0] - r[0][1], s);
    qq[1] = div(r[0][2] + r[2][0], s);
    qq[2] = div(r[1][2] + r[2][1], s);
    qq[3] = s / 4;
  }
  if (qq[0] < 0)
    for (auto& c : qq) c = -c;
  return normalise_into(qq, q);
}

i32 raw_to_q(std::int16_t raw, const RawScale& s) {
  return rshr32(mul32x16(s.mul, raw), s.shift);
}

}  // namespace

MargSampleQ sample_from_raw(const RawMargSample& raw, const RawScales& scales) {
  MargSampleQ s;
  s.t_us = raw.t_us;
  for (int i = 0; i < 3; ++i) {
    s.gyr[i] = raw_to_q(raw.gyr[i], scales.gyr);
    s.acc[i] = raw_to_q(raw.acc[i], scales.acc);
    s.mag[i] = raw_to_q(raw.mag[i], scales.mag);
  }
  s.valid = raw.valid;
  s.mag_fresh = raw.mag_fresh;
  return s;
}

namespace {

/// value·2^shift in K-bit mantissas (block floating point), all-zero → false.
template <std::size_t N>
bool blk(const i64 (&v)[N], i32 (&m)[N], int& shift, int bits) {
  return fx::block_bits<N>(v, m, shift, bits);
}

/// The full (non-tangent) step's direction [x·2^g − vy, ay] on one scale: x = det·ρ₀, vy = v·y,
/// ay = a·y as products of block mantissas, g the exponent of x relative to the others. x is
/// shifted left by at most `room` bits (keeping it within 2^61); beyond, the others go right.
void full_step(i64 x, i64 vy, const i64 (&ay)[3], int g, int room, i64 out[4]) {
  i64 a[3] = {ay[0], ay[1], ay[2]};
  if (g >= 0) {
    const int l = g < room ? g : room;
    x = fx::shl64(x, l);
    if (g > l) {
      vy = rshr64(vy, g - l);
      for (auto& v : a) v = rshr64(v, g - l);
    }
  } else {
    x = rshr64(x, -g > 62 ? 62 : -g);
  }
  out[0] = x - vy;
  for (int i = 0; i < 3; ++i) out[1 + i] = a[i];
}

/// The float core's gn_direction() in integers (see there for the derivation): the 4×4
/// system in the basis [q, q⊗e_i] reduced to the 3×3 Schur complement S = aT − v vᵀ,
/// solved by its adjugate. kPrecise = false: 15-bit mantissas, every product 16×16 (the
/// adjugate's minors exact in int32, applied by mul32x16): no 64-bit multiply. Precise:
/// 29-bit mantissas and 64-bit products. det = det(S) on the mantissa scale (fast path:
/// ≤ 2^45), the conditioning indicator.
template <bool kPrecise>
int schur_solve(const i32 hg[3], const i32 hb[3], const i32 db[3], const i32 e[6], bool tangent,
                i64 out[4], i64& det) {
  constexpr int K = kPrecise ? 29 : 15;
  const auto prod = [](i32 x, i32 y) -> i64 {
    if constexpr (kPrecise) return mul64(x, y);
    else return mul16(x, y);
  };
  for (int i = 0; i < 4; ++i) out[i] = 0;
  det = 0;
  const i32 dg[3] = {0, 0, fx::kOneQ15};
  // Exact Q28 / Q30 sums of 16×16 products of the Q15 inputs (u = h − d in Q14).
  i32 ug[3], ub[3];
  for (int i = 0; i < 3; ++i) {
    ug[i] = rshr32(static_cast<i64>(hg[i]) - dg[i], 1);
    ub[i] = rshr32(static_cast<i64>(hb[i]) - db[i], 1);
  }
  i64 a28 = static_cast<i64>(1) << 26;  // ¼
  i64 r0 = 0;                            // ρ₀ = Σ u·ε, Q14·e
  for (int i = 0; i < 3; ++i) {
    a28 += static_cast<i64>(mul16(ug[i], ug[i])) + mul16(ub[i], ub[i]);
    r0 += static_cast<i64>(mul16(ug[i], e[i])) + mul16(ub[i], e[3 + i]);
  }
  const auto cross = [](const i32* x, const i32* y, int i) -> i64 {
    const int j = (i + 1) % 3, k = (i + 2) % 3;
    return static_cast<i64>(mul16(x[j], y[k])) - mul16(x[k], y[j]);
  };
  i64 av30[4] = {fx::shl64(a28, 2), 0, 0, 0};  // a, v = Σ h × d (Q30)
  i64 rr30[4] = {fx::shl64(r0, 1), 0, 0, 0};  // ρ₀, ρ = −Σ h × ε on one scale (Q15·e)
  for (int i = 0; i < 3; ++i) {
    av30[1 + i] = cross(hg, dg, i) + cross(hb, db, i);
    rr30[1 + i] = -(cross(hg, e, i) + cross(hb, e + 3, i));
  }
  // T = Σ(|h|² I − h hᵀ), Q30, upper triangle 00 01 02 11 12 22.
  const int ti[6] = {0, 0, 0, 1, 1, 2}, tj[6] = {0, 1, 2, 1, 2, 2};
  i64 t30[6];
  for (int n = 0; n < 6; ++n) {
    const int i = ti[n], j = tj[n];
    if (i == j) {
      const int p = (i + 1) % 3, r = (i + 2) % 3;
      t30[n] = static_cast<i64>(mul16(hg[p], hg[p])) + mul16(hg[r], hg[r]) + mul16(hb[p], hb[p]) + mul16(hb[r], hb[r]);
    } else {
      t30[n] = -(static_cast<i64>(mul16(hg[i], hg[j])) + mul16(hb[i], hb[j]));
    }
  }
  i32 av[4], t[6], rr[4];
  int s_av = 0, s_t = 0, s_r = 0;
  (void)blk<4>(av30, av, s_av, K);  // a ≥ ¼: never zero
  if (!blk<6>(t30, t, s_t, K)) return 1;
  if (!blk<4>(rr30, rr, s_r, K)) return 2;
  // S = aT − vvᵀ: the two products on the larger of their two exponents.
  const int ep = s_av + s_t, eq = 2 * s_av;
  const int es = ep > eq ? ep : eq;
  i64 s64[6];
  for (int n = 0; n < 6; ++n)
    s64[n] = rshr64(prod(av[0], t[n]), es - ep) - rshr64(prod(av[1 + ti[n]], av[1 + tj[n]]), es - eq);
  i32 sm[6];
  int s_s = 0;
  if (!blk<6>(s64, sm, s_s, K)) return 1;
  // ρ' = aρ − vρ₀ (both products on exponent s_av + s_r).
  i64 rp64[3];
  for (int i = 0; i < 3; ++i) rp64[i] = prod(av[0], rr[1 + i]) - prod(av[1 + i], rr[0]);
  i32 rp[3];
  int s_rp = 0;
  if (!blk<3>(rp64, rp, s_rp, K)) return 2;
  // Adjugate of S (symmetric): minors, then Sylvester (s00 > 0, leading 2×2 minor > 0, det > 0).
  const i32 s00 = sm[0], s01 = sm[1], s02 = sm[2], s11 = sm[3], s12 = sm[4], s22 = sm[5];
  const i64 c64[6] = {prod(s11, s22) - prod(s12, s12), prod(s02, s12) - prod(s01, s22),
                      prod(s01, s12) - prod(s02, s11), prod(s00, s22) - prod(s02, s02),
                      prod(s01, s02) - prod(s00, s12), prod(s00, s11) - prod(s01, s01)};
  if (s00 <= 0 || c64[5] <= 0) return 1;
  i32 c[6];
  if constexpr (kPrecise) {
    int s_c = 0;
    if (!blk<6>(c64, c, s_c, 30)) return 1;
  } else {
    // For a positive semi-definite S with |s| ≤ 2^15 every cofactor is within 2^30.
    for (int n = 0; n < 6; ++n) {
      if (fx::abs64(c64[n]) > (static_cast<i64>(1) << 30)) return 1;
      c[n] = static_cast<i32>(c64[n]);
    }
  }
  const auto cp = [](i32 cof, i32 x) -> i64 {
    if constexpr (kPrecise) return mul64(cof, x);
    else return fx::mul32x16(cof, x);
  };
  det = cp(c[0], s00) + cp(c[1], s01) + cp(c[2], s02);
  if (det <= 0) return 1;
  const int ci[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};
  i64 y[3];
  for (int i = 0; i < 3; ++i) y[i] = cp(c[ci[i][0]], rp[0]) + cp(c[ci[i][1]], rp[1]) + cp(c[ci[i][2]], rp[2]);
  if (tangent) {
    for (int i = 0; i < 3; ++i) out[1 + i] = y[i];
    return 0;
  }
  // Full step: [z₀, z_v] ∝ [det·ρ₀·2^G − v·y, a·y] (exponents worked out in docs/fixed-point.md).
  i32 yk[3], dk[1];
  int s_y = 0, s_d = 0;
  if (!blk<3>(y, yk, s_y, K)) return 2;
  const i64 d1[1] = {det};
  (void)blk<1>(d1, dk, s_d, K);
  const int sigma_s = s_s + es - 60, sigma_r = s_rp + s_av + s_r - 60;
  const int g = s_d + (s_r - s_av + sigma_s - sigma_r) - s_y;
  const i64 ay[3] = {prod(av[0], yk[0]), prod(av[0], yk[1]), prod(av[0], yk[2])};
  full_step(prod(dk[0], rr[0]), prod(av[1], yk[0]) + prod(av[2], yk[1]) + prod(av[3], yk[2]), ay, g,
            60 - 2 * K, out);
  return 0;
}

/// The fast path of schur_solve() in 32-bit arithmetic: fixed Q formats whose bounds are
/// worked out below, 15-bit block mantissas found with 32-bit operations, every product 16×16
/// (the adjugate applied by mul32x16); int64 only for det and the result. Same outputs and
/// return codes as schur_solve<false>, with the residual given as 14-bit mantissas.
int schur_fast(const i32 hg[3], const i32 hb[3], const i32 db[3], const i32 e[6], bool tangent,
               i64 out[4], i64& det) {
  using fx::block_bits32;
  det = 0;
  // out is written on success; on failure it is zeroed here (not up front: an aggregate zero
  // on the hot path is a memset call on Thumb-1).
  const auto fail = [out](int rc) {
    for (int i = 0; i < 4; ++i) out[i] = 0;
    return rc;
  };
  // u = h − d, Q14 (|u| ≤ 2^15): d_g = [0, 0, 1].
  const i32 ug0 = rshr32(hg[0], 1), ug1 = rshr32(hg[1], 1), ug2 = rshr32(hg[2] - fx::kOneQ15, 1);
  const i32 ub0 = rshr32(hb[0] - db[0], 1), ub1 = rshr32(hb[1] - db[1], 1), ub2 = rshr32(hb[2] - db[2], 1);
  // a = |u_g|² + |u_b|² + ¼, Q26: each square ≤ 2^30 taken to Q26, a ≤ 8.25 < 2^3.05.
  const i32 a26 = (1 << 24) + ((ug0 * ug0) >> 2) + ((ug1 * ug1) >> 2) + ((ug2 * ug2) >> 2) +
                  ((ub0 * ub0) >> 2) + ((ub1 * ub1) >> 2) + ((ub2 * ub2) >> 2);
  // ρ₀ = u·ε, Q14·e: |u| ≤ 2^15 and |ε| ≤ √3·2^14 per reference, so |ρ₀| ≤ 1.74·2^30.
  const i32 r0 = ug0 * e[0] + ug1 * e[1] + ug2 * e[2] + ub0 * e[3] + ub1 * e[4] + ub2 * e[5];
  // ρ = −(h_g × ε_g + h_b × ε_b), halved to Q14·e (each cross product ≤ √3·2^29).
  i32 rr[4] = {r0,
               -(((hg[1] * e[2] - hg[2] * e[1]) >> 1) + ((hb[1] * e[5] - hb[2] * e[4]) >> 1)),
               -(((hg[2] * e[0] - hg[0] * e[2]) >> 1) + ((hb[2] * e[3] - hb[0] * e[5]) >> 1)),
               -(((hg[0] * e[1] - hg[1] * e[0]) >> 1) + ((hb[0] * e[4] - hb[1] * e[3]) >> 1))};
  // v = h_g × d_g + h_b × d_b, Q26 (|v| ≤ 2): h_g × e_z = (h_g,y, −h_g,x, 0).
  const i32 avv[4] = {a26,
                      hg[1] * 2048 + (((hb[1] * db[2]) >> 4) - ((hb[2] * db[1]) >> 4)),
                      -hg[0] * 2048 + (((hb[2] * db[0]) >> 4) - ((hb[0] * db[2]) >> 4)),
                      ((hb[0] * db[1]) >> 4) - ((hb[1] * db[0]) >> 4)};
  // T = Σ(|h|² I − h hᵀ), Q29 (entries ≤ 2^30): 00 01 02 11 12 22.
  const auto sq = [](i32 x) { return (x * x) >> 1; };
  const auto pr = [](i32 x, i32 y) { return (x * y) >> 1; };
  const i32 t29[6] = {sq(hg[1]) + sq(hg[2]) + sq(hb[1]) + sq(hb[2]), -(pr(hg[0], hg[1]) + pr(hb[0], hb[1])),
                      -(pr(hg[0], hg[2]) + pr(hb[0], hb[2])),        sq(hg[0]) + sq(hg[2]) + sq(hb[0]) + sq(hb[2]),
                      -(pr(hg[1], hg[2]) + pr(hb[1], hb[2])),        sq(hg[0]) + sq(hg[1]) + sq(hb[0]) + sq(hb[1])};
  i32 av[4], t[6], r[4];
  int s_av = 0, s_t = 0, s_r = 0;
  (void)block_bits32<4>(avv, av, s_av, 15);  // a ≥ ¼: never zero
  if (!block_bits32<6>(t29, t, s_t, 15)) return fail(1);
  if (!block_bits32<4>(rr, r, s_r, 15)) return fail(2);
  // S = aT − v vᵀ on absolute exponents (a, v: 2^(s_av−26); T: 2^(s_t−29)), each product
  // brought to the larger exponent plus one, so the difference stays within 2^30.
  const int ep = s_av + s_t - 55, eq = 2 * s_av - 52;
  const int es = (ep > eq ? ep : eq) + 1;
  const int dp = es - ep, dq = es - eq;
  static constexpr int kTi[6] = {0, 0, 0, 1, 1, 2}, kTj[6] = {0, 1, 2, 1, 2, 2};
  i32 s6[6];
  for (int n = 0; n < 6; ++n)
    s6[n] = rshr32(av[0] * t[n], dp) - rshr32(av[1 + kTi[n]] * av[1 + kTj[n]], dq);
  i32 sm[6];
  int s_s = 0;
  if (!block_bits32<6>(s6, sm, s_s, 15)) return fail(1);
  // ρ' = aρ − vρ₀, halved.
  const i32 rp3[3] = {(av[0] * r[1] >> 1) - (av[1] * r[0] >> 1), (av[0] * r[2] >> 1) - (av[2] * r[0] >> 1),
                      (av[0] * r[3] >> 1) - (av[3] * r[0] >> 1)};
  i32 rp[3];
  int s_rp = 0;
  if (!block_bits32<3>(rp3, rp, s_rp, 15)) return fail(2);
  // Adjugate (halved: every minor within 2^30), Sylvester's test, y = adj(S)·ρ'.
  const i32 s00 = sm[0], s01 = sm[1], s02 = sm[2], s11 = sm[3], s12 = sm[4], s22 = sm[5];
  const auto mn = [](i32 a, i32 b, i32 c, i32 d) { return ((a * b) >> 1) - ((c * d) >> 1); };
  const i32 c00 = mn(s11, s22, s12, s12), c01 = mn(s02, s12, s01, s22), c02 = mn(s01, s12, s02, s11);
  const i32 c11 = mn(s00, s22, s02, s02), c12 = mn(s01, s02, s00, s12), c22 = mn(s00, s11, s01, s01);
  if (s00 <= 0 || c22 <= 0) return fail(1);
  det = fx::mul32x16(c00, s00) + fx::mul32x16(c01, s01) + fx::mul32x16(c02, s02);
  if (det <= 0) return fail(1);
  const i64 y0 = fx::mul32x16(c00, rp[0]) + fx::mul32x16(c01, rp[1]) + fx::mul32x16(c02, rp[2]);
  const i64 y1 = fx::mul32x16(c01, rp[0]) + fx::mul32x16(c11, rp[1]) + fx::mul32x16(c12, rp[2]);
  const i64 y2 = fx::mul32x16(c02, rp[0]) + fx::mul32x16(c12, rp[1]) + fx::mul32x16(c22, rp[2]);
  if (tangent) {
    out[0] = 0;
    out[1] = y0;
    out[2] = y1;
    out[3] = y2;
    return 0;
  }
  // Full step: [z₀, z_v] ∝ [det·ρ₀·2^g − v·y, a·y] (docs/fixed-point.md, "Gauss–Newton step").
  const i64 y[3] = {y0, y1, y2};
  i32 yk[3], dk[1];
  int s_y = 0, s_d = 0;
  if (!fx::block15<3>(y, yk, s_y)) return fail(2);
  const i64 d1[1] = {det};
  (void)fx::block15<1>(d1, dk, s_d);
  const int sigma_s = s_s + es, sigma_r = s_rp + s_av + s_r - 39;
  const int g = s_d + (sigma_s - sigma_r + s_r + 12 - s_av) - s_y;
  const i64 ay[3] = {mul16(av[0], yk[0]), mul16(av[0], yk[1]), mul16(av[0], yk[2])};
  full_step(mul16(dk[0], r[0]),
            static_cast<i64>(mul16(av[1], yk[0])) + mul16(av[2], yk[1]) + mul16(av[3], yk[2]), ay, g, 30, out);
  return 0;
}

}  // namespace

int AgofFixed::gn_direction(const i32 h_g15[3], const i32 h_b15[3], const i32 d_b15[3],
                            const i32 eps15[6], bool tangent, i64 out[4], GnPath path) {
  i64 det = 0;
  if (path != GnPath::Precise) {
    const int rc = schur_fast(h_g15, h_b15, d_b15, eps15, tangent, out, det);
    // A well-conditioned S gives det near 2^44 on the fast path's scale; below 2^kFastDetMin
    // its 15-bit rounding would show in the direction (and a failure may be a near-singular
    // S it cannot resolve): solve again on 29-bit mantissas.
    if (path == GnPath::Fast || rc == 2 || (rc == 0 && det >= (static_cast<i64>(1) << kFastDetMin)))
      return rc;
  }
  return schur_solve<true>(h_g15, h_b15, d_b15, eps15, tangent, out, det);
}

AgofFixed::AgofFixed(const AgofFixedSettings& settings) : settings_(settings) { reset(); }

void AgofFixed::reset() {
  q_ = QuatQ30{};
  for (int i = 0; i < 3; ++i) {
    acc_lp_[i] = rest_gyr_lp_[i] = rest_acc_lp_[i] = 0;
    bias_[i] = 0;
    b_ref_[i] = m_prev_[i] = 0;
  }
  b_ref_[0] = m_prev_[0] = fx::kOneQ15;
  rest_us_ = 0;
  g_norm_q16_ = 9 * 65536 + 53084;  // 9.81, as the float core's reset (unused until init)
  m0_norm_q16_ = 50 * 65536;
  acc_reject_us_ = mag_reject_us_ = since_init_us_ = 0;
  last_t_us_ = 0;
  have_time_ = false;
  initialised_ = false;
  recover_us_ = wait_start_us_ = 0;
  waiting_ = recovering_ = win_active_ = have_field_ = false;
  win_norm_ = win_v_ = 0;
  win_n_ = 0;
  recover_total_us_ = 0;
  dtc_[0].dt_us = dtc_[1].dt_us = 0;
  dtc_next_ = dtc_cur_ = 0;
  dt_recomputed_ = 0;
  diag_ = AgofFixedDiagnostics{};
  counters_ = AgofFixedCounters{};
}

void AgofFixed::set_gyro_bias(const i32 bias_q30[3]) {
  for (int i = 0; i < 3; ++i) bias_[i] = fx::clamp32(bias_q30[i], settings_.max_bias_q30);
}

void AgofFixed::update_dt_constants(i32 dt_us) {
  if (dtc_[dtc_cur_].dt_us == dt_us) return;
  const std::uint8_t other = static_cast<std::uint8_t>(dtc_cur_ ^ 1u);
  if (dtc_[other].dt_us == dt_us) {
    dtc_cur_ = other;
    return;
  }
  dtc_cur_ = dtc_next_;
  dtc_next_ = static_cast<std::uint8_t>(dtc_next_ ^ 1u);
  ++dt_recomputed_;
  DtConstants& c = dtc_[dtc_cur_];
  c.dt_us = dt_us;
  const i64 dt = dt_us;
  c.dt_q30 = sat32(fx::div_round(fx::shl64(dt, 30), 1000000));
  c.beta_dt_q30 = rshr32(mul64(settings_.beta_q24, c.dt_q30), qfmt::kGain);
  c.startup_beta_dt_q30 = rshr32(mul64(settings_.startup_beta_q24, c.dt_q30), qfmt::kGain);
  c.zeta_dt = Coef::from(mul64(settings_.zeta_q30, c.dt_q30), qfmt::kZeta + qfmt::kDt);
  const auto k = [dt](i64 tau_us) { return Coef::from(fx::div_round(fx::shl64(dt, 30), tau_us + dt), 30); };
  c.k_acc_lp = k(settings_.acc_lp_tau_us);
  c.k_acc_lp_startup = k(kStartupLpTauUs);
  c.k_rest_lp = k(kRestLpTauUs);
  c.k_rest_bias = k(settings_.rest_bias_tau_us);
}

bool AgofFixed::vector_ok(const i32 (&v)[3], bool valid, i32 range, i32 bound, std::uint32_t& implausible) {
  if (!valid) return false;  // non-finite at the boundary
  if (bound > 0)
    for (int i = 0; i < 3; ++i)
      if (fx::uabs32(v[i]) > static_cast<u32>(bound)) {
        diag_.flags |= flag::kImplausible;
        ++implausible;
        return false;
      }
  if (all_zero(v)) return false;
  if (range > 0)
    for (int i = 0; i < 3; ++i)
      if (fx::uabs32(v[i]) >= static_cast<u32>(range)) return false;  // saturated
  return true;
}

bool AgofFixed::learn_field(const i32 (&mag)[3], const i32 (&q15)[4]) {
  // The float core's learn_field(): north on the field's horizontal part as the estimate sees it.
  i32 mu[3];
  const i64 m64[3] = {mag[0], mag[1], mag[2]};
  if (!fx::unit15(m64, mu)) return false;
  Rot r;
  rotation(q15, r);
  i64 e[3];
  rotate_q15(r, mu, e);  // Q30
  const i32 e0 = sat32(e[0]), e1 = sat32(e[1]);
  const i64 hz = static_cast<i64>(fx::isqrt64(static_cast<u64>(mul64(e0, e0)) + static_cast<u64>(mul64(e1, e1))));
  const i64 nb[3] = {hz, 0, e[2]};
  if (!fx::unit15(nb, b_ref_)) return false;
  for (int i = 0; i < 3; ++i) m_prev_[i] = mu[i];
  m0_norm_q16_ = sat32(norm3(mag));
  have_field_ = true;
  win_norm_ = win_v_ = 0;
  win_n_ = 0;
  win_active_ = settings_.field_window;
  return true;
}

bool AgofFixed::try_initialise(const MargSampleQ& s, bool acc_ok, bool mag_ok, bool gyro_ok) {
  if (!acc_ok) return false;
  QuatQ30 q0;
  const bool with_field = settings_.use_mag && mag_ok && s.mag_fresh && triad_q30(s.acc, s.mag, q0);
  if (!with_field) {
    if (settings_.use_mag) {
      if (settings_.imu_after_us <= 0) return false;
      if (!waiting_) {
        waiting_ = true;
        wait_start_us_ = s.t_us;
      }
      if (s.t_us - wait_start_us_ < settings_.imu_after_us) return false;
    }
    // Heading 0: TRIAD with a sensor axis away from the vertical (|up_x| < 0.9) as the field.
    const i64 ax2 = mul64(s.acc[0], s.acc[0]);
    const i64 n2 = ax2 + mul64(s.acc[1], s.acc[1]) + mul64(s.acc[2], s.acc[2]);
    const bool use_x = ax2 < n2 - n2 / 5 - n2 / 100;  // up_x² < 0.81
    const i32 axis[3] = {use_x ? 65536 : 0, use_x ? 0 : 65536, 0};
    if (!triad_q30(s.acc, axis, q0)) return false;
  }
  q_ = q0;
  i32 q15[4];
  q15_of(q0, q15);
  for (int i = 0; i < 3; ++i) {
    acc_lp_[i] = sat32(fx::shl64(s.acc[i], qfmt::kAccLp - qfmt::kAcc));
    rest_gyr_lp_[i] = gyro_ok ? sat32(fx::shl64(s.gyr[i], qfmt::kRestGyr - qfmt::kGyr)) : 0;
    rest_acc_lp_[i] = sat32(fx::shl64(s.acc[i], qfmt::kAccLp - qfmt::kAcc));
  }
  rest_us_ = 0;
  g_norm_q16_ = settings_.gravity_q16 > 0 ? settings_.gravity_q16 : sat32(norm3(s.acc));
  have_field_ = false;
  if (with_field) {
    if (!learn_field(s.mag, q15)) return false;
    // TRIAD puts north on the field's horizontal part: as the float core, b_ref from R(q₀) m̂
    // with its west component dropped.
    Rot r;
    rotation(q15, r);
    i64 e[3];
    rotate_q15(r, m_prev_, e);  // Q30
    e[1] = 0;
    if (!fx::unit15(e, b_ref_)) return false;
  } else {
    b_ref_[0] = fx::kOneQ15;
    b_ref_[1] = b_ref_[2] = 0;
    Rot r;
    rotation(q15, r);
    i64 h[3];
    predict(r, b_ref_, h);
    for (int i = 0; i < 3; ++i) m_prev_[i] = fx::clamp32(rshr32(h[i], 15), fx::kOneQ15);
  }
  acc_reject_us_ = mag_reject_us_ = 0;
  since_init_us_ = 0;
  waiting_ = false;
  initialised_ = true;
  return true;
}

UpdateStatus AgofFixed::update(const MargSampleQ& s) {
  ++counters_.samples;
  // Field by field (a struct assignment becomes a memset call on Thumb-1).
  diag_.status = UpdateStatus::WaitingForInit;
  diag_.flags = 0;
  diag_.dt_us = diag_.gain_q24 = diag_.acc_norm_error_q16 = diag_.mag_norm_error_q16 = 0;
  for (int i = 0; i < 3; ++i) diag_.gyro_bias_q30[i] = bias_[i];
  if (!valid()) {
    ++counters_.waiting_for_init;
    return diag_.status = UpdateStatus::WaitingForInit;
  }

  bool gyro_ok = (s.valid & MargSampleQ::kGyrValid) != 0;
  if (gyro_ok && settings_.max_gyro_q20 > 0) {
    const u32 lim = static_cast<u32>(settings_.max_gyro_q20);
    if (fx::uabs32(s.gyr[0]) > lim || fx::uabs32(s.gyr[1]) > lim || fx::uabs32(s.gyr[2]) > lim) {
      gyro_ok = false;  // beyond any gyro's output: skipped like a non-finite reading
      diag_.flags |= flag::kImplausible;
      ++counters_.gyro_implausible;
    }
  }
  const bool acc_ok = vector_ok(s.acc, (s.valid & MargSampleQ::kAccValid) != 0, settings_.acc_range_q16,
                                settings_.max_acc_q16, counters_.acc_implausible);
  const bool mag_ok = settings_.use_mag &&
                      vector_ok(s.mag, (s.valid & MargSampleQ::kMagValid) != 0, settings_.mag_range_q16,
                                settings_.max_mag_q16, counters_.mag_implausible);
  if (!acc_ok) diag_.flags |= flag::kAccInvalid | flag::kAccRejected;
  if (!mag_ok) diag_.flags |= settings_.use_mag ? flag::kMagInvalid | flag::kMagRejected : flag::kMagRejected;
  if (!s.mag_fresh) diag_.flags |= flag::kMagStale;

  if (!initialised_) {
    if (try_initialise(s, acc_ok, mag_ok, gyro_ok)) {
      last_t_us_ = s.t_us;
      have_time_ = true;
      ++counters_.advanced;
      diag_.flags &= static_cast<std::uint16_t>(~(flag::kAccRejected | flag::kMagRejected));
      if (!have_field_) {
        diag_.flags |= flag::kImuOnly | flag::kMagRejected;
        ++counters_.imu_only;
      }
      return diag_.status = UpdateStatus::Initialised;
    }
    ++counters_.waiting_for_init;
    return diag_.status = UpdateStatus::WaitingForInit;
  }

  // Stamps far apart in either direction: the difference is taken without overflow.
  const i64 dt_us = have_time_ ? static_cast<i64>(static_cast<u64>(s.t_us) - static_cast<u64>(last_t_us_)) : 0;
  if (dt_us <= 0 || dt_us > settings_.max_dt_us) {
    last_t_us_ = s.t_us;
    have_time_ = true;
    ++counters_.bad_time;
    return diag_.status = UpdateStatus::BadTime;
  }
  if (!gyro_ok) {
    ++counters_.bad_gyro;
    return diag_.status = UpdateStatus::BadGyro;
  }
  last_t_us_ = s.t_us;
  update_dt_constants(static_cast<i32>(dt_us));
  const DtConstants& c = dtc_[dtc_cur_];
  diag_.dt_us = static_cast<i32>(dt_us);
  since_init_us_ += dt_us;
  const bool startup = since_init_us_ <= settings_.startup_us;
  if (startup) diag_.flags |= flag::kStartup;
  if (!startup) recovering_ = false;
  if (recovering_) diag_.flags |= flag::kRecovering;

  if (settings_.gyro_range_q20 > 0)
    for (int i = 0; i < 3; ++i)
      if (fx::uabs32(s.gyr[i]) >= static_cast<u32>(settings_.gyro_range_q20)) diag_.flags |= flag::kGyroSaturated;

  // 1. Gyro with bias removed; θ = ω_c Δt / 2 (Q20 × Q30 → Q29: 3 64-bit products).
  i32 theta[3];
  for (int i = 0; i < 3; ++i) {
    const i32 wc = sat32(static_cast<i64>(s.gyr[i]) - rshr64(bias_[i], qfmt::kBias - qfmt::kGyr));
    theta[i] = rshr32(mul64(wc, c.dt_q30), qfmt::kGyr + qfmt::kDt - qfmt::kTheta + 1);
  }

  // Low-pass of the accelerometer in the strapdown frame (AgofSettings::acc_lp_tau_s), kept
  // in the sensor frame as the float core does it (advance_lp()).
  i32 acc_in[3] = {s.acc[0], s.acc[1], s.acc[2]};
  if (settings_.acc_lp_tau_us > 0) {
    advance_lp(theta, acc_lp_);
    if (acc_ok) {
      const Coef& k = startup ? c.k_acc_lp_startup : c.k_acc_lp;  // shorter τ in start-up
      for (int i = 0; i < 3; ++i) {
        const i32 a20 = sat32(fx::shl64(s.acc[i], qfmt::kAccLp - qfmt::kAcc));
        acc_lp_[i] = sat32(acc_lp_[i] + k.mul(fx::sub_sat(a20, acc_lp_[i])));
        acc_in[i] = acc_lp_[i];  // Q20: only its direction is used
      }
    }
  }

  i32 q15[4];
  q15_of(q_, q15);
  Rot r;
  rotation(q15, r);

  // 2. Adaptive measurement vectors. A, M and the predictions in Q30 (int64).
  const i64 h_g[3] = {r.r30[6], r.r30[7], r.r30[8]};  // h(q, [0,0,1]) = third row of R
  i32 hg15[3];
  for (int i = 0; i < 3; ++i) hg15[i] = fx::clamp32(rshr32(r.r30[6 + i], 15), fx::kOneQ15);  // = h_g, int32 shift
  i64 A[3] = {h_g[0], h_g[1], h_g[2]};  // rejected: predicted gravity, rows carry no error
  i32 a15[3];
  bool acc_used = false;
  if (acc_ok) {
    diag_.acc_norm_error_q16 = sat32(norm3_fast(s.acc) - g_norm_q16_);
    bool use = startup || settings_.acc_gate_q16 <= 0 || norm_within(s.acc, g_norm_q16_, settings_.acc_gate_q16);
    if (!use) {
      diag_.flags |= flag::kAccDisturbed;
      if (settings_.max_reject_us > 0 && acc_reject_us_ >= settings_.max_reject_us) {
        use = true;
        diag_.flags |= flag::kRejectTimeout;
        ++counters_.reject_timeouts;
      }
    }
    if (use && fx::unit15(acc_in, a15)) {
      for (int i = 0; i < 3; ++i) A[i] = fx::shl64(a15[i], 15);
      acc_reject_us_ = 0;
      acc_used = true;
    } else {
      diag_.flags |= flag::kAccRejected;
      acc_reject_us_ += dt_us;
    }
  }

  i32 b15[3] = {b_ref_[0], b_ref_[1], b_ref_[2]};
  i64 M[3];  // set on both paths below
  i32 m_unit[3];
  m_unit[0] = m_unit[1] = m_unit[2] = 0;
  bool mag_used = false;
  bool field_in_use = false;
  if (mag_ok && (s.mag_fresh || settings_.use_stale_mag)) {
    if (!have_field_ && learn_field(s.mag, q15))  // a field after an accelerometer-only start
      for (int i = 0; i < 3; ++i) b15[i] = b_ref_[i];
    (void)fx::unit15(s.mag, m_unit);  // mag_ok: not zero
    i64 e[3];
    rotate_q15(r, m_unit, e);  // unit field in the earth frame, Q30
    diag_.mag_norm_error_q16 = sat32(norm3_fast(s.mag) - m0_norm_q16_);
    bool disturbed = settings_.mag_gate_q16 > 0 && !norm_within(s.mag, m0_norm_q16_, settings_.mag_gate_q16);
    if (win_active_) {
      // Start-up window: |m₀| and the reference from the sums over the phase; the vertical
      // part against the accelerometer (â·m̂), as the float core.
      if (startup && !recovering_) {
        if (acc_used) {
          win_norm_ += norm3_fast(s.mag);
          win_v_ += rshr64(static_cast<i64>(mul16(a15[0], m_unit[0])) + mul16(a15[1], m_unit[1]) + mul16(a15[2], m_unit[2]), 15);
          ++win_n_;
        }
      } else {
        if (win_n_ > 0) {
          const i64 v = fx::clamp64(fx::div_round(win_v_, win_n_), fx::kOneQ15);  // Q15
          const i64 h = static_cast<i64>(fx::isqrt64(static_cast<u64>((static_cast<i64>(1) << 30) - v * v)));
          const i64 nb[3] = {h, 0, v};
          if (fx::unit15(nb, b_ref_)) {
            m0_norm_q16_ = sat32(fx::div_round(win_norm_, win_n_));
            for (int i = 0; i < 3; ++i) b15[i] = b_ref_[i];
            diag_.mag_norm_error_q16 = sat32(norm3_fast(s.mag) - m0_norm_q16_);
            disturbed = settings_.mag_gate_q16 > 0 && !norm_within(s.mag, m0_norm_q16_, settings_.mag_gate_q16);
          }
        }
        win_active_ = false;
      }
    }
    if (startup) disturbed = false;
    if (disturbed) {
      diag_.flags |= flag::kMagDisturbed;
      if (settings_.max_reject_us > 0 && mag_reject_us_ >= settings_.max_reject_us) {
        // The field has changed for good: re-learn the reference from the current estimate
        // (the field as it sees it, west component included: no heading jump).
        if (fx::unit15(e, b_ref_)) {
          m0_norm_q16_ = sat32(norm3(s.mag));
          for (int i = 0; i < 3; ++i) b15[i] = b_ref_[i];
          disturbed = false;
          diag_.flags |= flag::kRejectTimeout;
          ++counters_.reject_timeouts;
        }
      }
    }
    if (!disturbed) {
      for (int i = 0; i < 3; ++i) M[i] = fx::shl64(m_unit[i], 15);
      mag_used = true;
      mag_reject_us_ = 0;
      if (settings_.mag_heading_only && !startup) {
        // Heading-only field: the measured horizontal direction about h_g, the reference's dip.
        const i32 d15 = rshr32(mul16(m_unit[0], hg15[0]) + mul16(m_unit[1], hg15[1]) + mul16(m_unit[2], hg15[2]), 15);
        i32 hz[3];
        for (int i = 0; i < 3; ++i) hz[i] = m_unit[i] - rshr32(mul16(d15, hg15[i]), 15);
        const i32 hn2 = mul16(hz[0], hz[0]) + mul16(hz[1], hz[1]) + mul16(hz[2], hz[2]);  // Q30
        i32 hu[3];
        if (hn2 > 1074 && fx::unit15(hz, hu)) {  // |hz| > 1e-3
          const i32 bh = static_cast<i32>(fx::isqrt32(static_cast<u32>(mul16(b15[0], b15[0]) + mul16(b15[1], b15[1]))));
          for (int i = 0; i < 3; ++i) M[i] = static_cast<i64>(mul16(bh, hu[i])) + mul16(b15[2], hg15[i]);
        }
      }
      field_in_use = true;
    }
  }
  if (!mag_used) {
    // Adaptive reference: the last measurement vector carried to earth and back; without
    // any field (6D), a horizontal earth vector.
    diag_.flags |= flag::kMagRejected;
    mag_reject_us_ += dt_us;
    if (have_field_) {
      i64 be[3];
      rotate_q15(r, m_prev_, be);  // Q30
      for (int i = 0; i < 3; ++i) b15[i] = fx::clamp32(rshr32(be[i], 15), fx::kOneQ15);
    } else {
      b15[0] = fx::kOneQ15;
      b15[1] = b15[2] = 0;
    }
    predict(r, b15, M);
  }
  if (!have_field_ || !settings_.use_mag ||
      (settings_.imu_after_us > 0 && mag_reject_us_ >= settings_.imu_after_us)) {
    diag_.flags |= flag::kImuOnly;
    ++counters_.imu_only;
  }
  if (diag_.flags & flag::kAccRejected) ++counters_.acc_rejected;
  if (diag_.flags & flag::kMagRejected) ++counters_.mag_rejected;

  // Fast re-convergence (the float core's rule): inclination and the heading TRIAD would
  // see, (1 − cos θ_i) + (1 − cos θ_h) > 1 − cos θ ⇔ (1 − cos θ_i + cos θ)·S > D with
  // cos θ_h = D/S; Q30 from the Q15 vectors.
  if (settings_.recover_time_us > 0) {
    i64 ic = fx::kOneQ30, dd = 1, ss = 1;  // no information: cos = 1
    if (acc_used) {
      ic = static_cast<i64>(mul16(hg15[0], a15[0])) + mul16(hg15[1], a15[1]) + mul16(hg15[2], a15[2]);
      if (field_in_use) {
        i64 hb30[3];
        predict(r, b15, hb30);
        i32 mp[3], hp[3];
        i32 m15[3], h15[3];
        for (int i = 0; i < 3; ++i) {
          m15[i] = fx::clamp32(rshr32(sat32(M[i]), 15), fx::kOneQ15);
          h15[i] = fx::clamp32(rshr32(sat32(hb30[i]), 15), fx::kOneQ15);
        }
        const i32 ma = rshr32(mul16(m15[0], a15[0]) + mul16(m15[1], a15[1]) + mul16(m15[2], a15[2]), 15);
        const i32 ha = rshr32(mul16(h15[0], a15[0]) + mul16(h15[1], a15[1]) + mul16(h15[2], a15[2]), 15);
        for (int i = 0; i < 3; ++i) {
          mp[i] = m15[i] - rshr32(mul16(ma, a15[i]), 15);
          hp[i] = h15[i] - rshr32(mul16(ha, a15[i]), 15);
        }
        const i64 nm = static_cast<i64>(mul16(mp[0], mp[0])) + mul16(mp[1], mp[1]) + mul16(mp[2], mp[2]);
        const i64 nh = static_cast<i64>(mul16(hp[0], hp[0])) + mul16(hp[1], hp[1]) + mul16(hp[2], hp[2]);
        const i64 p = rshr64(mul64(sat32(nm), sat32(nh)), 30);  // Q30
        if (p > 107374) {  // 1e-4
          ss = static_cast<i64>(fx::isqrt64(static_cast<u64>(p) << 30));  // Q30
          dd = static_cast<i64>(mul16(mp[0], hp[0])) + mul16(mp[1], hp[1]) + mul16(mp[2], hp[2]);
        }
      }
    }
    const auto off = [&](i64 cth) {
      if (ss == 1) return ic < cth;
      return rshr64(mul64(sat32(fx::kOneQ30 - ic + cth), sat32(ss)), 30) > dd;
    };
    if (!startup) {
      recover_us_ = off(settings_.recover_cos_q30) ? recover_us_ + dt_us : 0;
      if (recover_us_ >= settings_.recover_time_us) {
        since_init_us_ = 0;  // from the next sample on
        recover_us_ = 0;
        recover_total_us_ = 0;
        recovering_ = true;
        ++counters_.recoveries;
      }
    } else if (recovering_) {
      recover_total_us_ += dt_us;
      if (off(settings_.recover_fine_cos_q30) && recover_total_us_ < 4 * settings_.startup_us &&
          since_init_us_ > settings_.startup_us / 2)
        since_init_us_ = settings_.startup_us / 2;
    }
  }

  // 3–4. Residual and the Gauss–Newton direction Δq = q ⊗ z (gn_direction(), the float
  //      core's 3×3 form), from 15-bit predictions and a block-floating-point residual.
  i64 h_b[3];
  predict(r, b15, h_b);
  // ε in Q29 (|ε| ≤ 2 per component: within int32), then 14-bit mantissas.
  const i32 eps[6] = {rshr32(h_g[0] - A[0], 1), rshr32(h_g[1] - A[1], 1), rshr32(h_g[2] - A[2], 1),
                      rshr32(h_b[0] - M[0], 1), rshr32(h_b[1] - M[1], 1), rshr32(h_b[2] - M[2], 1)};
  i32 e14[6];
  int esh = 0;
  i32 x[4];  // q̇_ε = q ⊗ x, Q15 unit, or zero: no correction
  x[0] = x[1] = x[2] = x[3] = 0;  // (element stores: an aggregate zero becomes a memset call on Thumb-1)
  if (fx::block_bits32<6>(eps, e14, esh, 14)) {
    i32 hb15[3];
    for (int i = 0; i < 3; ++i) hb15[i] = fx::clamp32(rshr32(h_b[i], 15), fx::kOneQ15);
    i64 z[4];
    const int rc = gn_direction(hg15, hb15, b15, e14, settings_.tangent_step, z);
    if (rc == 1) {
      diag_.flags |= flag::kSolveFailed;
      ++counters_.solve_failed;
    } else if (rc == 0) {
      (void)fx::unit15(z, x);  // z = 0 (no direction) leaves x zero
    }
  }

  // 5. Simplified fusion: q ← normalise(q + q ⊗ ([0, θ] − β Δt x)).
  const i32 beta_dt = startup ? c.startup_beta_dt_q30 : c.beta_dt_q30;
  diag_.gain_q24 = startup ? settings_.startup_beta_q24 : settings_.beta_q24;
  i32 step[4];  // Q29
  step[0] = -rshr32(mul32x16(beta_dt, x[0]), 16);
  for (int i = 0; i < 3; ++i) step[1 + i] = fx::sub_sat(theta[i], rshr32(mul32x16(beta_dt, x[1 + i]), 16));
  i64 qn[4];
  quat_step(q_, step, qn);
  (void)normalise_into(qn, q_);  // all-zero is unreachable; the previous state is kept then

  // 6. Gyro bias: rest detection (low-passed gyro) or ω_e = vec(2 q* ⊗ q̇_ε), b += ζ ω_e Δt.
  bool at_rest = false;
  if (settings_.rest_gyro_q24 > 0) {
    i32 dg[3], da[3];
    for (int i = 0; i < 3; ++i) {
      const i32 g24 = sat32(fx::shl64(s.gyr[i], qfmt::kRestGyr - qfmt::kGyr));
      rest_gyr_lp_[i] = sat32(rest_gyr_lp_[i] + c.k_rest_lp.mul(fx::sub_sat(g24, rest_gyr_lp_[i])));
      dg[i] = fx::sub_sat(g24, rest_gyr_lp_[i]);
      const i32 a20 = sat32(fx::shl64(s.acc[i], qfmt::kAccLp - qfmt::kAcc));
      if (acc_ok) rest_acc_lp_[i] = sat32(rest_acc_lp_[i] + c.k_rest_lp.mul(fx::sub_sat(a20, rest_acc_lp_[i])));
      da[i] = fx::sub_sat(a20, rest_acc_lp_[i]);
    }
    const bool still = acc_ok && sq_norm_less(dg, settings_.rest_gyro_q24) &&
                       sq_norm_less(rest_gyr_lp_, settings_.rest_max_rate_q24) &&
                       sq_norm_less(da, settings_.rest_acc_q20);
    rest_us_ = still ? rest_us_ + dt_us : 0;
    at_rest = rest_us_ >= settings_.rest_time_us;
  }
  if (at_rest) {
    diag_.flags |= flag::kAtRest;
    for (int i = 0; i < 3; ++i) {
      const i64 lp30 = fx::shl64(rest_gyr_lp_[i], qfmt::kBias - qfmt::kRestGyr);
      const i64 nb = bias_[i] + c.k_rest_bias.mul(sat32(lp30 - bias_[i]));
      bias_[i] = sat32(fx::clamp64(nb, settings_.max_bias_q30));
    }
  } else {
    // ω_e = vec(2 q* ⊗ q ⊗ x) = 2 vec(x), Q30
    for (int i = 0; i < 3; ++i) {
      const i64 nb = bias_[i] + c.zeta_dt.mul(sat32(fx::shl64(x[1 + i], 16)));
      bias_[i] = sat32(fx::clamp64(nb, settings_.max_bias_q30));
    }
  }

  // 7. Remember the measurement vector for the adaptive reference.
  // (M: the measured direction, or its heading-only form, as the float core keeps it.)
  if (mag_used)
    for (int i = 0; i < 3; ++i) m_prev_[i] = fx::clamp32(rshr32(sat32(M[i]), 15), fx::kOneQ15);

  for (int i = 0; i < 3; ++i) diag_.gyro_bias_q30[i] = bias_[i];
  ++counters_.advanced;
  return diag_.status = UpdateStatus::Ok;
}

}  // namespace marg
