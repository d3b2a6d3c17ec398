// AGOF float core: one update per sample, see agof.hpp and ../shared/spec/agof.md.
#include "marg/agof.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "marg/float_bits.hpp"

namespace marg {
namespace {

constexpr float kTinyStep = 1e-9f;  // |Δq| below this: no correction direction exists
// During start-up the low-pass is shortened so a poor first sample is forgotten within the
// phase, while the accelerations of someone already walking are still smoothed.
constexpr float kStartupLpTau = 0.3f;  // s

/// Dip (inclination) of the field below the horizontal plane defined by the accelerometer.
float dip_angle(const Vec3& acc_unit, const Vec3& mag_unit) {
  float s = -acc_unit.dot(mag_unit);
  s = s > 1.0f ? 1.0f : (s < -1.0f ? -1.0f : s);
  return std::asin(s);
}

float clampf(float v, float lim) { return v > lim ? lim : (v < -lim ? -lim : v); }

// The plausibility, validity and saturation checks compare |v_i| with the limits as bit
// patterns (float_bits.hpp).
using float_bits::kInf;
using float_bits::limit_bits;
using float_bits::max_abs_bits;

/// Agof::predict(q, (0, 0, 1)) without the terms that multiply the zero components (the same
/// products and sums in the same order, so the same bits).
Vec3 predict_up(const Quat& q) {
  const float w = q[0], x = q[1], y = q[2], z = q[3];
  return Vec3(2.0f * (x * z - w * y), 2.0f * (w * x + y * z), 2.0f * (0.5f - x * x - y * y));
}

}  // namespace

AgofSettings AgofSettings::paper() {
  AgofSettings s;  // the struct's defaults are the paper's reading
  return s;
}

namespace {
std::int64_t seconds_to_us(float s) {
  return s > 0.0f ? static_cast<std::int64_t>(std::llround(static_cast<double>(s) * 1e6)) : 0;
}
}  // namespace

Agof::Agof(const AgofSettings& settings)
    : settings_(settings),
      startup_us_(seconds_to_us(settings.startup_s)),
      max_reject_us_(seconds_to_us(settings.max_reject_s)),
      rest_time_us_(seconds_to_us(settings.rest_time_s)),
      // Δt is at most ~35 min (int32 µs): larger settings are clamped to that.
      max_dt_us_(std::min<std::int64_t>(seconds_to_us(settings.max_dt_s), 2147483647)),
      recover_cos_(std::cos(settings.recover_angle_rad)),
      recover_fine_cos_(std::cos(0.25f * settings.recover_angle_rad)),
      recover_time_us_(seconds_to_us(settings.recover_time_s)),
      imu_after_us_(seconds_to_us(settings.imu_after_s)),
      field_consistent_us_(seconds_to_us(settings.field_consistent_s)),
      rested_us_(seconds_to_us(3.0f * settings.rest_bias_tau_s)),
      gyro_limit_(limit_bits(plausible_limit(settings.gyro_range_rad_s, settings.max_gyro_rad_s))),
      acc_limit_(limit_bits(plausible_limit(settings.acc_range_m_s2, settings.max_acc_m_s2))),
      mag_limit_(limit_bits(plausible_limit(settings.mag_range_uT, settings.max_mag_uT))),
      gyro_range_(limit_bits(settings.gyro_range_rad_s)),
      acc_range_(limit_bits(settings.acc_range_m_s2)),
      mag_range_(limit_bits(settings.mag_range_uT)) {
  reset();
}

void Agof::reset() {
  q_ = quat_identity<float>();
  acc_lp_ = mag_lp_ = Vec3::Zero();
  rest_gyr_lp_ = rest_acc_lp_ = Vec3::Zero();
  rest_us_ = 0;
  bias_ = Vec3::Zero();
  b_ref_ = Vec3(1.0f, 0.0f, 0.0f);
  m_prev_ = Vec3(1.0f, 0.0f, 0.0f);
  g_norm_ = 9.81f;
  m0_norm_ = 50.0f;
  dip_ref_ = 0.0f;
  acc_reject_us_ = 0;
  mag_reject_us_ = 0;
  since_init_us_ = 0;
  recover_us_ = recover_total_us_ = 0;
  recovering_ = false;
  wait_start_us_ = 0;
  waiting_ = false;
  have_field_ = false;
  win_norm_ = win_v_ = 0.0f;
  win_n_ = 0;
  win_active_ = false;
  home_b_ = Vec3(1.0f, 0.0f, 0.0f);
  home_norm_ = 0.0f;
  ref_home_ = true;
  cand_norm_ = cand_v_ = 0.0f;
  cand_us_ = 0;
  mag_off_.reset();
  ref_offset_ = Vec3::Zero();
  moved_known_ = moved_ = false;
  moved_changes_ = 0;
  since_fresh_us_ = 0;
  catchup_us_ = 0;
  rested_ = false;
  rest_total_us_ = 0;
  clock_.reset();
  initialised_ = false;
  diag_ = AgofDiagnostics{};
  counters_ = AgofCounters{};
}

void Agof::set_gyro_bias(const Vec3& bias_rad_s) {
  if (!bias_rad_s.allFinite()) return;
  // + 0 turns a −0 into +0: update() relies on the bias never being −0 when it leaves out a
  // bias term that is off.
  for (int i = 0; i < 3; ++i) bias_[i] = clampf(bias_rad_s[i], settings_.max_bias_rad_s) + 0.0f;
}

Vec3 Agof::predict(const Quat& q, const Vec3& d) {
  const float w = q[0], x = q[1], y = q[2], z = q[3];
  const float dx = d[0], dy = d[1], dz = d[2];
  return Vec3(2.0f * dx * (0.5f - y * y - z * z) + 2.0f * dy * (w * z + x * y) +
                  2.0f * dz * (x * z - w * y),
              2.0f * dx * (x * y - w * z) + 2.0f * dy * (0.5f - x * x - z * z) +
                  2.0f * dz * (w * x + y * z),
              2.0f * dx * (w * y + x * z) + 2.0f * dy * (y * z - w * x) +
                  2.0f * dz * (0.5f - x * x - y * y));
}

Eigen::Matrix<float, 3, 4> Agof::jacobian(const Quat& q, const Vec3& d) {
  const float w = q[0], x = q[1], y = q[2], z = q[3];
  const float dx = d[0], dy = d[1], dz = d[2];
  Eigen::Matrix<float, 3, 4> j;
  j << 2.0f * (z * dy - y * dz), 2.0f * (y * dy + z * dz),
      2.0f * (-2.0f * y * dx + x * dy - w * dz), 2.0f * (-2.0f * z * dx + w * dy + x * dz),
      2.0f * (x * dz - z * dx), 2.0f * (y * dx - 2.0f * x * dy + w * dz),
      2.0f * (x * dx + z * dz), 2.0f * (-w * dx - 2.0f * z * dy + y * dz),
      2.0f * (y * dx - x * dy), 2.0f * (z * dx - w * dy - 2.0f * x * dz),
      2.0f * (w * dx + z * dy - 2.0f * y * dz), 2.0f * (x * dx + y * dy);
  return j;
}

namespace {
/// w·v, or v itself for a unit weight (1·v is v exactly, so both forms give the same bits; the
/// unit form has no multiplications by the weight).
template <bool kUnitWeight, typename T>
T weigh(float w, const T& v) {
  if constexpr (kUnitWeight) {
    return v;
  } else {
    return T(w * v);
  }
}

template <bool kUnitWeight>
bool gn_direction_impl(const Vec3& h_g, const Vec3& e_g, const Vec3& d_g, const Vec3& h_b, const Vec3& e_b,
                       const Vec3& d_b, float w_b, Quat& z) {
  // In the orthonormal basis U = [q, q⊗e_x, q⊗e_y, q⊗e_z] (unit q), the ½-form Jacobian of
  // each reference is J U = [2(h − d), 2[h]×]: J q = 2(h − d) by Euler's theorem (h is d plus
  // a quadratic form in q), and along q⊗e_i the forms move as the rotation does,
  // ∂/∂δ Rᵀ(q⊗[1, δ/2]) d = [h]×. So Uᵀ(JᵀJ + q qᵀ)U = 4[[a, vᵀ], [v, T]] and UᵀJᵀε = 2[ρ₀; ρ]
  // with, summed over the references with their weights,
  //   a = Σ|h − d|² + ¼,  v = Σ h × d,  T = Σ(|h|² I − h hᵀ),  ρ₀ = Σ(h − d)·ε,  ρ = −Σ h × ε,
  // and z = ½ [[a, vᵀ], [v, T]]⁻¹ [ρ₀; ρ]. The 3×3 Schur complement S = aT − v vᵀ gives
  // S z_v = aρ − vρ₀ and z₀ = (ρ₀ − v·z_v)/a, so the 4×4 factorisation becomes a 3×3 LDLᵀ.
  const Vec3 u_g = h_g - d_g;
  const Vec3 u_b = h_b - d_b;
  const float a = u_g.squaredNorm() + weigh<kUnitWeight>(w_b, u_b.squaredNorm()) + 0.25f;
  const Vec3 v = h_g.cross(d_g) + weigh<kUnitWeight>(w_b, h_b.cross(d_b));
  const float r0 = u_g.dot(e_g) + weigh<kUnitWeight>(w_b, u_b.dot(e_b));
  const Vec3 r = -(h_g.cross(e_g) + weigh<kUnitWeight>(w_b, h_b.cross(e_b)));
  const float ng = h_g.squaredNorm(), nb = weigh<kUnitWeight>(w_b, h_b.squaredNorm());
  const auto t = [&](int i, int j) {
    return (i == j ? ng + nb : 0.0f) - h_g[i] * h_g[j] - weigh<kUnitWeight>(w_b, h_b[i]) * h_b[j];
  };
  const auto s = [&](int i, int j) { return a * t(i, j) - v[i] * v[j]; };
  const Vec3 rs = a * r - r0 * v;
  // LDLᵀ of S; a non-positive pivot means JᵀJ + qqᵀ is not positive definite.
  const float d0 = s(0, 0);
  if (!(d0 > 0.0f)) return false;
  const float s01 = s(0, 1), s02 = s(0, 2);
  const float l10 = s01 / d0, l20 = s02 / d0;
  const float d1 = s(1, 1) - l10 * s01;
  if (!(d1 > 0.0f)) return false;
  const float l21 = (s(1, 2) - l20 * s01) / d1;
  const float d2 = s(2, 2) - l20 * s02 - l21 * l21 * d1;
  if (!(d2 > 0.0f)) return false;
  const float y0 = rs[0];
  const float y1 = rs[1] - l10 * y0;
  const float y2 = rs[2] - l20 * y0 - l21 * y1;
  const float z3 = y2 / d2;
  const float z2 = y1 / d1 - l21 * z3;
  const float z1 = y0 / d0 - l10 * z2 - l20 * z3;
  z << 0.5f * (r0 - v[0] * z1 - v[1] * z2 - v[2] * z3) / a, 0.5f * z1, 0.5f * z2, 0.5f * z3;
  return z.allFinite();
}
}  // namespace

bool Agof::gn_direction(const Vec3& h_g, const Vec3& e_g, const Vec3& d_g, const Vec3& h_b,
                        const Vec3& e_b, const Vec3& d_b, float w_b, Quat& z) {
  return w_b == 1.0f ? gn_direction_impl<true>(h_g, e_g, d_g, h_b, e_b, d_b, w_b, z)
                     : gn_direction_impl<false>(h_g, e_g, d_g, h_b, e_b, d_b, w_b, z);
}

std::uint16_t Agof::check_vector(const Vec3& v, std::uint32_t range, std::uint32_t limit,
                                 std::uint32_t& implausible) {
  const std::uint32_t m = max_abs_bits(v);
  if (m >= kInf) return 1;
  if (m > limit) {
    diag_.flags |= flag::kImplausible;
    ++implausible;
    return 2;
  }
  if (!(v.squaredNorm() > 0.0f)) return 1;
  if (m >= range) return 1;
  return 0;
}

bool Agof::offset_moved() {
  // A function of the offset in use and ref_offset_ only: computed again when either changed.
  if (!moved_known_ || mag_off_.changes() != moved_changes_) {
    moved_ = (mag_off_.offset() - ref_offset_).norm() > std::max(1.0f, 0.25f * settings_.mag_gate_uT);
    moved_changes_ = mag_off_.changes();
    moved_known_ = true;
  }
  return moved_;
}

void Agof::learn_field(const Vec3& m, const Vec3& acc_unit) {
  // A reference with north on the field's horizontal part as the current estimate sees it.
  const float mn = m.norm();
  m_prev_ = m / mn;
  const Vec3 e = rotate_to_earth<float>(q_, m_prev_);
  b_ref_ = Vec3(std::sqrt(e[0] * e[0] + e[1] * e[1]), 0.0f, e[2]).normalized();
  m0_norm_ = mn;
  dip_ref_ = dip_angle(acc_unit, m_prev_);
  home_b_ = b_ref_;
  home_norm_ = mn;
  ref_home_ = true;
  have_field_ = true;
  ref_offset_ = mag_off_.offset();
  moved_known_ = false;
  win_norm_ = win_v_ = 0.0f;
  win_n_ = 0;
  win_active_ = settings_.field_window;
}

bool Agof::try_initialise(const MargSample& s, bool acc_ok, bool mag_ok) {
  if (!acc_ok) return false;
  Quat q0;
  bool with_field = settings_.use_mag && mag_ok && s.mag_fresh && triad_nwu<float>(s.acc, s.mag, q0);
  if (!with_field) {
    // IMU-only start: without a magnetometer at all, or after imu_after_s without a usable one.
    if (settings_.use_mag) {
      if (imu_after_us_ <= 0) return false;
      if (!waiting_) {
        waiting_ = true;
        wait_start_us_ = s.t_us;
      }
      if (s.t_us - wait_start_us_ < imu_after_us_) return false;
    }
    // Heading 0: TRIAD with a sensor axis away from the vertical in place of the field.
    const Vec3 up = s.acc.normalized();
    const Vec3 axis = std::fabs(up[0]) < 0.9f ? Vec3(1.0f, 0.0f, 0.0f) : Vec3(0.0f, 1.0f, 0.0f);
    if (!triad_nwu<float>(s.acc, axis, q0)) return false;
  }
  q_ = q0;
  acc_lp_ = s.acc;
  mag_lp_ = with_field ? s.mag : Vec3::Zero();
  rest_gyr_lp_ = s.gyr;  // the caller checked it (or zeroed it)
  rest_acc_lp_ = s.acc;
  rest_us_ = 0;
  const float an = s.acc.norm();
  g_norm_ = settings_.gravity_m_s2 > 0.0f ? settings_.gravity_m_s2 : an;
  have_field_ = false;
  if (with_field) {
    learn_field(s.mag, s.acc / an);
    b_ref_ = rotate_to_earth<float>(q_, m_prev_);
    b_ref_[1] = 0.0f;  // TRIAD puts north on the field's horizontal part: remove rounding
    b_ref_.normalize();
    home_b_ = b_ref_;
  } else {
    b_ref_ = Vec3(1.0f, 0.0f, 0.0f);
    m_prev_ = predict(q_, b_ref_);
  }
  acc_reject_us_ = mag_reject_us_ = 0;
  since_init_us_ = 0;
  waiting_ = false;
  initialised_ = true;
  return true;
}

UpdateStatus Agof::update(const MargSample& s) {
  ++counters_.samples;
  diag_ = AgofDiagnostics{};
  diag_.gyro_bias = bias_;

  const std::uint32_t gyr_max = max_abs_bits(s.gyr);
  bool gyro_ok = gyr_max < kInf;
  if (gyro_ok && gyr_max > gyro_limit_) {
    // Beyond any gyro's output: the rotation over this step is unknown. Skipped like a
    // non-finite reading (the next sample integrates across it, bounded by max_dt).
    gyro_ok = false;
    diag_.flags |= flag::kImplausible;
    ++counters_.gyro_implausible;
  }
  const bool acc_ok = check_vector(s.acc, acc_range_, acc_limit_, counters_.acc_implausible) == 0;
  bool mag_ok = settings_.use_mag && check_vector(s.mag, mag_range_, mag_limit_, counters_.mag_implausible) == 0;
  if (!acc_ok) diag_.flags |= flag::kAccInvalid | flag::kAccRejected;
  if (!mag_ok) diag_.flags |= settings_.use_mag ? flag::kMagInvalid | flag::kMagRejected : flag::kMagRejected;
  if (!s.mag_fresh) diag_.flags |= flag::kMagStale;

  if (!initialised_) {
    // The clock starts at the initialising sample: nothing before it is integrated.
    MargSample s0 = s;
    if (!gyro_ok) s0.gyr = Vec3::Zero();
    s0.mag -= mag_off_.offset();
    if (try_initialise(s0, acc_ok, mag_ok)) {
      clock_.anchor(s.t_us);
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

  std::int64_t dt_us = 0;
  const UpdateStatus ts = clock_.step(s.t_us, max_dt_us_, gyro_ok, dt_us);
  if (ts != UpdateStatus::Ok) {
    ++(ts == UpdateStatus::BadTime ? counters_.bad_time : counters_.bad_gyro);
    return diag_.status = ts;
  }
  // 0 < Δt ≤ max_dt here, so the µs count fits int32 (a single VCVT, where int64 → float is a
  // library call on 32-bit cores).
  const float dt = static_cast<float>(static_cast<std::int32_t>(dt_us)) * 1e-6f;
  diag_.dt_s = dt;
  since_init_us_ += dt_us;
  const bool startup = since_init_us_ <= startup_us_;
  if (startup) diag_.flags |= flag::kStartup;
  if (!startup) recovering_ = false;
  if (recovering_) diag_.flags |= flag::kRecovering;

  Vec3 gyr = s.gyr;
  if (gyr_max >= gyro_range_)
    diag_.flags |= flag::kGyroSaturated;

  // 1. Gyro with bias removed (q̇_ω = ½ q ⊗ [0, ω_c] enters the fusion below).
  const Vec3 wc = gyr - bias_;

  // Online hard-iron estimate (mag_offset): fed the raw field, its offset in use subtracted.
  Vec3 mag = s.mag;
  if (settings_.mag_offset) {
    mag_off_.update(wc, dt, s.mag, mag_ok && s.mag_fresh);
    mag = s.mag - mag_off_.offset();
    if (mag_ok && !(mag.squaredNorm() > 0.0f)) {
      mag_ok = false;  // the whole reading was offset: no direction left
      diag_.flags |= flag::kMagInvalid | flag::kMagRejected;
    }
  }

  // Optional low-pass of acc/mag in a gyro-only (strapdown) frame (AgofSettings::acc_lp_tau_s),
  // kept in this sample's sensor frame: the strapdown frame advances by Δq ∝ [1, θ] with
  // θ = ω_c Δt/2 each sample, so a vector fixed in it moves in the sensor frame by R(Δq)ᵀ,
  //   v ← v − 2 (θ × v − θ × (θ × v)) / (1 + |θ|²)   (exact for the normalised Δq).
  // The same state as integrating a strapdown quaternion and rotating there and back, at a
  // fraction of the cost (no quaternion to renormalise, no rotation matrices).
  Vec3 acc_in = s.acc;
  Vec3 mag_in = mag;
  if (settings_.acc_lp_tau_s > 0.0f || settings_.mag_lp_tau_s > 0.0f) {
    const Vec3 th = (0.5f * dt) * wc;
    const float r = 2.0f / (1.0f + th.squaredNorm());
    const auto advance = [&th, r](Vec3& v) {
      const Vec3 p = th.cross(v);
      const Vec3 n = v - r * (p - th.cross(p));
      if (n.allFinite()) v = n;  // an absurd (overflowing) rate does not poison the state
    };
    // A state is advanced only when its filter is on (the other one is never read).
    if (settings_.acc_lp_tau_s > 0.0f) advance(acc_lp_);
    if (settings_.mag_lp_tau_s > 0.0f) advance(mag_lp_);
    if (settings_.acc_lp_tau_s > 0.0f && acc_ok) {
      const float tau = startup ? kStartupLpTau : settings_.acc_lp_tau_s;
      acc_lp_ += (dt / (tau + dt)) * (s.acc - acc_lp_);
      acc_in = acc_lp_;
    }
    if (settings_.mag_lp_tau_s > 0.0f && mag_ok && (s.mag_fresh || settings_.use_stale_mag)) {
      const float tau = startup ? kStartupLpTau : settings_.mag_lp_tau_s;
      mag_lp_ += (dt / (tau + dt)) * (mag - mag_lp_);
      mag_in = mag_lp_;
    }
  }

  // 2. Adaptive measurement vectors.
  const Vec3 g_ref(0.0f, 0.0f, 1.0f);
  const Vec3 h_g = predict_up(q_);
  Vec3 A = h_g;  // rejected: predicted gravity, its rows carry no error
  if (acc_ok) {
    const float an = s.acc.norm();
    diag_.acc_norm_error = an - g_norm_;
    bool use = startup || settings_.acc_gate_m_s2 <= 0.0f ||
               std::fabs(diag_.acc_norm_error) <= settings_.acc_gate_m_s2;
    if (!use) {
      diag_.flags |= flag::kAccDisturbed;
      if (max_reject_us_ > 0 && acc_reject_us_ >= max_reject_us_) {
        use = true;  // a sensor cannot be gated out forever: the gyro would drift unchecked
        diag_.flags |= flag::kRejectTimeout;
        ++counters_.reject_timeouts;
      }
    }
    if (use) {
      A = acc_in.normalized();
      acc_reject_us_ = 0;
    } else {
      diag_.flags |= flag::kAccRejected;
      acc_reject_us_ += dt_us;
    }
  }

  // Time the fresh field sample of this update stands for (mag_rate_gain, heading_zeta).
  since_fresh_us_ = std::min(since_fresh_us_ + dt_us, max_dt_us_);
  std::int64_t field_us = dt_us;
  if (mag_ok && s.mag_fresh) {
    field_us = since_fresh_us_;
    since_fresh_us_ = 0;
  }
  Vec3 b = b_ref_;
  Vec3 M;
  bool mag_used = false;
  bool field_in_use = false;
  if (mag_ok && (s.mag_fresh || settings_.use_stale_mag)) {
    const float mn = mag.norm();
    const Vec3 m_unit = mag_in.normalized();
    if (!have_field_) {
      // A field after an accelerometer-only start (or after a long absence that left none):
      // it becomes the reference, north on its horizontal part. The heading error this leaves
      // is corrected at the correction rate, not by a jump.
      learn_field(mag_in, acc_in.normalized());
      b = b_ref_;
    }
    // The unit field in the earth frame, computed when a branch below needs it.
    Vec3 e_cache;
    bool have_e = false;
    const auto earth_field = [&]() -> const Vec3& {
      if (!have_e) {
        e_cache = rotate_to_earth<float>(q_, m_unit);
        have_e = true;
      }
      return e_cache;
    };
    diag_.mag_norm_error = mn - m0_norm_;
    bool disturbed = settings_.mag_gate_uT > 0.0f &&
                     std::fabs(diag_.mag_norm_error) > settings_.mag_gate_uT;
    if (acc_ok && settings_.mag_dip_gate_rad > 0.0f) {
      diag_.dip_error_rad = dip_angle(acc_in.normalized(), m_unit) - dip_ref_;
      if (std::fabs(diag_.dip_error_rad) > settings_.mag_dip_gate_rad) disturbed = true;
    }
    if (win_active_) {
      // Start-up window: |m₀| and the reference from the mean over the phase, not one sample.
      // The vertical component is taken against the accelerometer (â·m̂), not the estimate,
      // which is still converging in this phase.
      if (startup && !recovering_) {
        if (acc_ok) {
          win_norm_ += mn;
          win_v_ += acc_in.normalized().dot(m_unit);
          ++win_n_;
        }
      } else {
        if (win_n_ > 0) {
          const float n = static_cast<float>(win_n_);
          const float v = std::clamp(win_v_ / n, -1.0f, 1.0f);
          m0_norm_ = home_norm_ = win_norm_ / n;
          b_ref_ = home_b_ = Vec3(std::sqrt(1.0f - v * v), 0.0f, v);
          b = b_ref_;
          diag_.mag_norm_error = mn - m0_norm_;
          disturbed = settings_.mag_gate_uT > 0.0f && std::fabs(diag_.mag_norm_error) > settings_.mag_gate_uT;
        }
        win_active_ = false;
      }
    }
    if (settings_.mag_offset && have_field_ && !startup && !win_active_ && offset_moved()) {
      // The offset in use has moved since the reference was learned: the reference is learned
      // again from the corrected field, north on its horizontal part (the field without the
      // offset is the earth's, so its horizontal part is magnetic north; the heading the
      // uncorrected field left converges to it at the correction rate).
      const Vec3& e = earth_field();
      b_ref_ = home_b_ = b = Vec3(std::sqrt(e[0] * e[0] + e[1] * e[1]), 0.0f, e[2]).normalized();
      m0_norm_ = home_norm_ = mn;
      ref_home_ = true;
      ref_offset_ = mag_off_.offset();
      moved_known_ = false;
      if (acc_ok) dip_ref_ = dip_angle(acc_in.normalized(), m_unit);
      diag_.mag_norm_error = 0.0f;
      disturbed = false;
    }
    if (startup) disturbed = false;
    if (disturbed) {
      diag_.flags |= flag::kMagDisturbed;
      const Vec3& e = earth_field();
      const float tol = settings_.field_dip_tol_rad;
      // Candidate for a new reference: a field that stays self-consistent (norm and dip).
      if (std::fabs(mn - cand_norm_) <= 0.5f * settings_.mag_gate_uT && std::fabs(e[2] - cand_v_) <= tol) {
        cand_us_ += dt_us;
      } else {
        cand_norm_ = mn;
        cand_v_ = e[2];
        cand_us_ = 0;
      }
      const bool consistent = cand_us_ >= field_consistent_us_;
      if (field_consistent_us_ > 0 && consistent && !ref_home_ &&
          std::fabs(mn - home_norm_) <= settings_.mag_gate_uT && std::fabs(e[2] - home_b_[2]) <= tol) {
        // The field first learned is back, and steady (the steel has gone): restore it
        // without waiting for max_reject_s.
        b_ref_ = b = home_b_;
        m0_norm_ = home_norm_;
        ref_home_ = true;
        disturbed = false;
      } else if (max_reject_us_ > 0 && mag_reject_us_ >= max_reject_us_ && consistent) {
        // The field has changed for good (a new room, steel nearby): re-learn the reference
        // from the current estimate, keeping north where the filter believes it is: the
        // reference is the field as the estimate sees it, west component included (forcing
        // it onto north would turn the heading by the disturbance's horizontal angle).
        b_ref_ = e;
        m0_norm_ = mn;
        ref_home_ = false;
        if (acc_ok) dip_ref_ = dip_angle(acc_in.normalized(), m_unit);
        b = b_ref_;
        disturbed = false;
        diag_.flags |= flag::kRejectTimeout;
        ++counters_.reject_timeouts;
      }
    } else {
      cand_norm_ = 0.0f;  // no candidate while the field agrees with the reference
      cand_us_ = 0;
    }
    if (!disturbed) {
      M = m_unit;
      if (settings_.mag_heading_only && !startup) {
        // Keep the horizontal direction (about the predicted vertical h_g), impose the
        // reference's dip: the field rows then differ from their prediction only in heading.
        const Vec3 hz = m_unit - m_unit.dot(h_g) * h_g;
        const float hn = hz.norm();
        if (hn > 1e-3f) M = (std::sqrt(b[0] * b[0] + b[1] * b[1]) / hn) * hz + b[2] * h_g;
      }
      mag_used = true;
      mag_reject_us_ = 0;
      field_in_use = true;
    }
  }
  if (settings_.mag_catchup > 1.0f && have_field_ && mag_ok && s.mag_fresh && !startup && !field_in_use) {
    // A fresh field rejected: its time is to be caught up once the field is in use again.
    constexpr std::int64_t kMaxCatchupUs = 60000000;  // at most a minute of drift
    catchup_us_ = std::min(catchup_us_ + field_us, kMaxCatchupUs);
  }
  if (!mag_used) {
    // Adaptive reference: the last measurement vector, carried into the earth frame and back,
    // so the magnetometer rows carry no error while the sensor is rejected; without any field
    // (6D), a horizontal earth vector serves the same purpose.
    diag_.flags |= flag::kMagRejected;
    mag_reject_us_ += dt_us;
    b = have_field_ ? rotate_to_earth<float>(q_, m_prev_) : Vec3(1.0f, 0.0f, 0.0f);
  }
  const Vec3 h_b = predict(q_, b);  // predicted field (q_ is not changed before step 5)
  if (!mag_used) M = h_b;
  if (!have_field_ || (imu_after_us_ > 0 && mag_reject_us_ >= imu_after_us_) || !settings_.use_mag) {
    diag_.flags |= flag::kImuOnly;
    ++counters_.imu_only;
  }
  if (diag_.flags & flag::kAccRejected) ++counters_.acc_rejected;
  if (diag_.flags & flag::kMagRejected) ++counters_.mag_rejected;

  // Fast re-convergence: a large disagreement that persists restarts the start-up phase,
  // which then lasts while the disagreement stays above a quarter of the angle (at most
  // four phases in all).
  if (recover_time_us_ > 0 && settings_.recover_angle_rad > 0.0f) {
    // Inclination: predicted against measured gravity. Heading: the predicted and the
    // measured field projected on the plane normal to the measured gravity (the heading
    // TRIAD would see; a rotation about the field itself moves gravity only a little when
    // the dip is steep). Combined as (1 − cos θ_i) + (1 − cos θ_h) ≈ (θ_i² + θ_h²)/2 against
    // 1 − cos θ.
    const bool acc_in_use = !(diag_.flags & flag::kAccRejected);
    const float incl_cos = acc_in_use ? h_g.dot(A) : 1.0f;
    float head_cos = 1.0f;
    if (field_in_use && acc_in_use) {
      const Vec3 mp = M - M.dot(A) * A, hp = h_b - h_b.dot(A) * A;
      const float p2 = mp.squaredNorm() * hp.squaredNorm();
      if (p2 > 1e-4f) head_cos = mp.dot(hp) / std::sqrt(p2);
    }
    const auto off = [&](float c) { return (1.0f - incl_cos) + (1.0f - head_cos) > 1.0f - c; };
    if (!startup) {
      recover_us_ = off(recover_cos_) ? recover_us_ + dt_us : 0;
      if (recover_us_ >= recover_time_us_) {
        since_init_us_ = 0;  // from the next sample on
        recover_us_ = 0;
        recover_total_us_ = 0;
        recovering_ = true;
        ++counters_.recoveries;
      }
    } else if (recovering_) {
      recover_total_us_ += dt_us;
      if (off(recover_fine_cos_) && recover_total_us_ < 4 * startup_us_)
        since_init_us_ = std::min(since_init_us_, startup_us_ / 2);
    }
  }

  // 3–4. Residual and one Gauss–Newton direction Δq = (JᵀJ + q qᵀ)⁻¹ Jᵀ ε, solved in the
  //      basis [q, q⊗e_x, q⊗e_y, q⊗e_z] (gn_direction()): Δq = q ⊗ z.
  Quat z;
  Quat x = Quat::Zero();  // q̇_ε = q ⊗ x
  Vec3 z_err = Vec3::Zero();  // the GN step before normalising: half the error rotation
  if (gn_direction(h_g, h_g - A, g_ref, h_b, h_b - M, b, settings_.mag_weight, z)) {
    if (settings_.tangent_step) z[0] = 0.0f;  // Δq − (q·Δq) q = q ⊗ [0, z_v]
    const float n = z.norm();                  // = |Δq| for unit q
    z_err = z.tail<3>();
    if (std::isfinite(n) && n > kTinyStep) x = settings_.normalise_step ? Quat(z / n) : z;
  } else {
    diag_.flags |= flag::kSolveFailed;
    ++counters_.solve_failed;
  }

  // 5. Fusion, with q̇_ω = q ⊗ [0, ½ω_c] and q̇_ε = q ⊗ x: both forms are q ← q + q ⊗ y.
  const float beta = startup ? settings_.startup_beta : settings_.beta;
  Quat y;
  if (settings_.fusion == FusionForm::Simplified) {
    // q + (q̇_ω − β q̇_ε) Δt; with a heading gain, the part of x about the predicted vertical
    // h_g (the heading correction) is scaled by β_h instead of β; mag_rate_gain applies it
    // over the time the fresh field sample stands for, mag_catchup raises it after a rejection.
    Vec3 corr = beta * x.tail<3>();
    float hb = (!startup && settings_.heading_beta > 0.0f) ? settings_.heading_beta : beta;
    if (rested_ && !startup && settings_.rested_heading_beta > 0.0f) hb = settings_.rested_heading_beta;
    if (settings_.mag_rate_gain && field_in_use && s.mag_fresh && !startup)
      hb *= static_cast<float>(static_cast<std::int32_t>(field_us)) / static_cast<float>(static_cast<std::int32_t>(dt_us));
    if (catchup_us_ > 0 && field_in_use && s.mag_fresh && !startup) {
      hb *= settings_.mag_catchup;
      catchup_us_ -= static_cast<std::int64_t>(settings_.mag_catchup * static_cast<float>(field_us));
      if (catchup_us_ < 0) catchup_us_ = 0;
    }
    if (hb != beta) corr += ((hb - beta) * h_g.dot(x.tail<3>())) * h_g;
    y << -beta * x[0] * dt, (0.5f * wc - corr) * dt;
    diag_.gain = beta;
  } else {
    // k (q − λ q̇_ε) + (1 − k)(q + q̇_ω Δt), λ = α |q̇_ω| Δt (|q̇_ω| = ½|ω_c| for unit q)
    const float lambda = settings_.alpha * 0.5f * wc.norm() * dt;
    const float denom = lambda / dt + beta;
    const float k = denom > 0.0f ? beta / denom : 0.0f;
    y << -k * lambda * x[0], (1.0f - k) * 0.5f * dt * wc - k * lambda * x.tail<3>();
    diag_.gain = k * lambda / dt;
  }
  const Quat q_new = q_ + quat_mul<float>(q_, y);
  const float qn = q_new.norm();
  if (std::isfinite(qn) && qn > 0.0f) {
    q_ = q_new / qn;
  }  // else: unreachable for finite inputs; keep the previous state rather than poison it

  // 6. Gyro bias drift: ω_e = vec(2 q* ⊗ q̇_ε), ω_b += ζ ω_e Δt; at rest (if enabled) the
  //    bias follows the low-passed gyro instead.
  bool at_rest = false;
  if (settings_.rest_gyro_rad_s > 0.0f) {
    constexpr float kRestLpTau = 0.5f;  // s, smooths noise before the thresholds
    const float kl = dt / (kRestLpTau + dt);
    rest_gyr_lp_ += kl * (gyr - rest_gyr_lp_);
    if (acc_ok) rest_acc_lp_ += kl * (s.acc - rest_acc_lp_);
    const float g2 = settings_.rest_gyro_rad_s * settings_.rest_gyro_rad_s;
    const float a2 = settings_.rest_acc_m_s2 * settings_.rest_acc_m_s2;
    const float r2 = settings_.rest_max_rate_rad_s * settings_.rest_max_rate_rad_s;
    const bool still = acc_ok && (gyr - rest_gyr_lp_).squaredNorm() < g2 &&
                       rest_gyr_lp_.squaredNorm() < r2 && (s.acc - rest_acc_lp_).squaredNorm() < a2;
    rest_us_ = still ? rest_us_ + dt_us : 0;
    at_rest = rest_us_ >= rest_time_us_;
  }
  if (at_rest) {
    diag_.flags |= flag::kAtRest;
    // Rested once the rest estimate has had three of its time constants (5 % of the bias it
    // started from left): a rest of a fraction of a second measures little.
    if (!rested_) {
      rest_total_us_ += dt_us;
      rested_ = rest_total_us_ >= rested_us_;
    }
    const float kb = dt / (settings_.rest_bias_tau_s + dt);
    for (int i = 0; i < 3; ++i)
      bias_[i] = clampf(bias_[i] + kb * (rest_gyr_lp_[i] - bias_[i]), settings_.max_bias_rad_s);
  } else {
    // ω_e = vec(2 q* ⊗ q ⊗ x) = 2 vec(x); heading_zeta: the un-normalised heading error about
    // h_g, over the time the fresh field sample stands for. A term that is off is not added:
    // ζ = 0 adds ±0 to a bias already within its limit, which leaves it as it is (a bias is
    // never −0: it starts at +0, set_gyro_bias() makes a −0 +0, and sums of terms that are not
    // both −0 and clamps cannot make one).
    const bool heading = settings_.heading_zeta > 0.0f && field_in_use && !startup;
    Vec3 hz = Vec3::Zero();
    if (heading) {
      const float dtm = static_cast<float>(static_cast<std::int32_t>(field_us)) * 1e-6f;
      hz = (settings_.heading_zeta * 2.0f * dtm * h_g.dot(z_err)) * h_g;
    }
    if (settings_.zeta != 0.0f) {
      for (int i = 0; i < 3; ++i)
        bias_[i] = clampf(bias_[i] + settings_.zeta * 2.0f * x[i + 1] * dt + hz[i], settings_.max_bias_rad_s);
    } else if (heading) {
      for (int i = 0; i < 3; ++i) bias_[i] = clampf(bias_[i] + hz[i], settings_.max_bias_rad_s);
    }
  }

  // 7. Remember the measurement vector for the adaptive reference.
  if (mag_used) m_prev_ = M;

  diag_.gyro_bias = bias_;
  ++counters_.advanced;
  return diag_.status = UpdateStatus::Ok;
}

}  // namespace marg
