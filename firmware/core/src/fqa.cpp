// FQA float core (factored quaternion algorithm), see fqa.hpp.
#include "marg/fqa.hpp"

#include <cmath>

namespace marg {
namespace {

/// Finite, non-zero, and its squared norm neither under- nor overflows float.
bool usable(const Vec3& v) {
  const float n2 = v.squaredNorm();
  return v.allFinite() && n2 > 0.0f && std::isfinite(n2);
}

/// Half-angle pair (cos α/2, sin α/2) from (cos α, sin α), both from √ and one division: the
/// branch keeps the divisor ≥ √½, so neither small nor near-180° angles lose precision.
void half_angle(float c, float s, float& ch, float& sh) {
  if (c >= 0.0f) {
    ch = std::sqrt(0.5f * (1.0f + c));
    sh = s / (2.0f * ch);
  } else {
    sh = std::copysign(std::sqrt(0.5f * (1.0f - c)), s);
    ch = s / (2.0f * sh);
  }
}

/// The three factors for unit vectors whose elevation is away from ±90°.
bool solve_regular(const Vec3& a, const Vec3& m, Quat& q) {
  // Elevation (pitch about y): â_x = −sin θ, with cos θ ≥ 0 from the other two components.
  const float s_el = -a[0];
  const float c_el = std::sqrt(a[1] * a[1] + a[2] * a[2]);
  if (!(c_el > 0.0f)) return false;
  // Roll (about x): â_y = sin φ cos θ, â_z = cos φ cos θ.
  const float s_ro = a[1] / c_el;
  const float c_ro = a[2] / c_el;
  float ch_e, sh_e, ch_r, sh_r;
  const float r_el = std::sqrt(c_el * c_el + s_el * s_el);  // 1 up to rounding
  half_angle(c_el / r_el, s_el / r_el, ch_e, sh_e);
  half_angle(c_ro, s_ro, ch_r, sh_r);
  // Field in the level frame, R(q_e ⊗ q_r) m = R_y(θ) R_x(φ) m.
  const Vec3 mr(m[0], c_ro * m[1] - s_ro * m[2], s_ro * m[1] + c_ro * m[2]);
  const float mlx = c_el * mr[0] + s_el * mr[2];
  const float mly = mr[1];
  const float n = std::sqrt(mlx * mlx + mly * mly);
  if (!(n > 1e-3f)) return false;  // field within ~0.06° of vertical: heading undefined
  // Azimuth (about z): the level field must point to north (+x): [cos ψ, sin ψ] = [m_lx, −m_ly].
  float ch_a, sh_a;
  half_angle(mlx / n, -mly / n, ch_a, sh_a);
  const Quat qa(ch_a, 0.0f, 0.0f, sh_a);
  const Quat qe(ch_e, 0.0f, sh_e, 0.0f);
  const Quat qr(ch_r, sh_r, 0.0f, 0.0f);
  q = quat_mul<float>(qa, quat_mul<float>(qe, qr));
  return true;
}

}  // namespace

FqaSettings FqaSettings::paper() { return FqaSettings{}; }

Fqa::Fqa(const FqaSettings& settings) : settings_(settings) { reset(); }

void Fqa::reset() {
  q_ = quat_identity<float>();
  last_t_us_ = 0;
  have_time_ = false;
  initialised_ = false;
  diag_ = FqaDiagnostics{};
  counters_ = FqaCounters{};
}

bool Fqa::solve(const Vec3& acc, const Vec3& mag, float singularity_margin_rad, Quat& q,
                bool* used_offset) {
  if (used_offset) *used_offset = false;
  if (!usable(acc) || !usable(mag)) return false;
  const Vec3 a = acc / acc.norm();
  const Vec3 m = mag / mag.norm();
  Quat out;
  const float c_el = std::sqrt(a[1] * a[1] + a[2] * a[2]);
  if (c_el < std::sin(singularity_margin_rad)) {
    // Near ±90° elevation: solve for a virtual sensor frame S' = R_off S with R_off = R_y(90°)
    // (v' = [v_z, v_y, −v_x], so the vertical leaves the x axis), then q = q' ⊗ q_off.
    const Vec3 a2(a[2], a[1], -a[0]);
    const Vec3 m2(m[2], m[1], -m[0]);
    Quat q2;
    if (!solve_regular(a2, m2, q2)) return false;
    const float h = 0.70710678f;
    out = quat_mul<float>(q2, Quat(h, 0.0f, h, 0.0f));
    if (used_offset) *used_offset = true;
  } else if (!solve_regular(a, m, out)) {
    return false;
  }
  const float n = out.norm();
  if (!std::isfinite(n) || !(n > 0.0f)) return false;
  out /= n;
  if (out[0] < 0.0f) out = -out;
  q = out;
  return true;
}

UpdateStatus Fqa::update(const MargSample& in) {
  ++counters_.samples;
  diag_ = FqaDiagnostics{};
  // A channel beyond any chip's output becomes an invalid reading (marg/plausibility.hpp).
  MargSample s = in;
  diag_.flags |= screen_implausible(s, settings_.max_gyro_rad_s, settings_.max_acc_m_s2,
                                    settings_.max_mag_uT, counters_.implausible);
  const bool acc_ok = usable(s.acc);
  const bool mag_ok = usable(s.mag);
  const bool mag_use = mag_ok && (s.mag_fresh || settings_.use_stale_mag);
  if (!acc_ok) diag_.flags |= flag::kAccInvalid | flag::kAccRejected;
  if (!mag_ok) diag_.flags |= flag::kMagInvalid | flag::kMagRejected;
  if (!s.mag_fresh) diag_.flags |= flag::kMagStale;
  if (mag_ok && !mag_use) diag_.flags |= flag::kMagRejected;

  if (initialised_) {
    const std::int64_t dt_us = have_time_ ? s.t_us - last_t_us_ : 0;
    const auto max_dt_us = static_cast<std::int64_t>(settings_.max_dt_s * 1e6f);
    last_t_us_ = s.t_us;
    have_time_ = true;
    if (dt_us <= 0 || dt_us > max_dt_us) {
      ++counters_.bad_time;
      return diag_.status = UpdateStatus::BadTime;
    }
  }

  Quat q;
  bool offset = false;
  const bool solved = acc_ok && mag_use &&
                      solve(s.acc, s.mag, settings_.singularity_margin_rad, q, &offset);
  if (!initialised_) {
    if (!solved) {
      ++counters_.waiting_for_init;
      return diag_.status = UpdateStatus::WaitingForInit;
    }
    q_ = q;
    initialised_ = true;
    last_t_us_ = s.t_us;
    have_time_ = true;
    ++counters_.advanced;
    diag_.offset_frame = offset;
    return diag_.status = UpdateStatus::Initialised;
  }
  if (solved) {
    q_ = q;
    diag_.offset_frame = offset;
    if (offset) ++counters_.offset_frame;
  } else {
    // Unusable pair (or a vertical field): keep the last orientation rather than guess.
    if (acc_ok && mag_use) diag_.flags |= flag::kMagRejected;
    ++counters_.held;
  }
  ++counters_.advanced;
  return diag_.status = UpdateStatus::Ok;
}

}  // namespace marg
