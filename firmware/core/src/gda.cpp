// GDA float core (Madgwick's gradient-descent MARG filter), see gda.hpp.
#include "marg/gda.hpp"

#include <cmath>

namespace marg {
namespace {

constexpr float kTinyGradient = 1e-12f;  // |∇f| below this: the estimate already fits

float clampf(float v, float lim) { return v > lim ? lim : (v < -lim ? -lim : v); }

/// Finite, non-zero, and its squared norm neither under- nor overflows float.
bool usable(const Vec3& v) {
  const float n2 = v.squaredNorm();
  return v.allFinite() && n2 > 0.0f && std::isfinite(n2);
}

/// Adds Jᵀ f of one reference d = [dx, 0, dz] to the gradient, where
/// f = h(q, d) − s, h written from the "½ − y² − z²" forms (Madgwick's eq. 25/29).
void add_gradient(const Quat& q, float dx, float dz, const Vec3& s, Eigen::Vector4f& grad) {
  const float w = q[0], x = q[1], y = q[2], z = q[3];
  const float fx = 2.0f * dx * (0.5f - y * y - z * z) + 2.0f * dz * (x * z - w * y) - s[0];
  const float fy = 2.0f * dx * (x * y - w * z) + 2.0f * dz * (w * x + y * z) - s[1];
  const float fz = 2.0f * dx * (w * y + x * z) + 2.0f * dz * (0.5f - x * x - y * y) - s[2];
  // Rows of J = ∂f/∂[w, x, y, z].
  grad[0] += (-2.0f * dz * y) * fx + (-2.0f * dx * z + 2.0f * dz * x) * fy + (2.0f * dx * y) * fz;
  grad[1] += (2.0f * dz * z) * fx + (2.0f * dx * y + 2.0f * dz * w) * fy +
             (2.0f * dx * z - 4.0f * dz * x) * fz;
  grad[2] += (-4.0f * dx * y - 2.0f * dz * w) * fx + (2.0f * dx * x + 2.0f * dz * z) * fy +
             (2.0f * dx * w - 4.0f * dz * y) * fz;
  grad[3] += (-4.0f * dx * z + 2.0f * dz * x) * fx + (-2.0f * dx * w + 2.0f * dz * y) * fy +
             (2.0f * dx * x) * fz;
}

}  // namespace

GdaSettings GdaSettings::paper() {
  GdaSettings s;
  const float deg = kPi<float> / 180.0f;
  const float k = std::sqrt(0.75f);
  s.beta = k * 5.0f * deg;   // 0.0756 rad/s
  s.zeta = k * 0.2f * deg;   // 0.0030 rad/s²
  s.field = GdaFieldReference::Paper;
  s.init = GdaInit::Triad;
  s.use_stale_mag = false;
  return s;
}

GdaSettings GdaSettings::xio() {
  GdaSettings s;
  s.beta = 0.12f;
  s.zeta = 0.0f;
  s.field = GdaFieldReference::XioHalfLength;
  s.init = GdaInit::BroadExample;
  s.use_stale_mag = true;
  return s;
}

Gda::Gda(const GdaSettings& settings) : settings_(settings) { reset(); }

void Gda::reset() {
  q_ = quat_identity<float>();
  bias_ = Vec3::Zero();
  clock_.reset();
  initialised_ = false;
  diag_ = GdaDiagnostics{};
  counters_ = GdaCounters{};
}

bool Gda::broad_example_init(const Vec3& acc, const Vec3& mag, Quat& q) {
  if (!usable(acc) || !usable(mag)) return false;
  // Unit inputs first (the example code uses raw ones; the normalised columns are the same).
  const Vec3 z = acc / acc.norm();
  const Vec3 x = z.cross(-mag / mag.norm()).cross(z);
  const Vec3 y = z.cross(x);
  const float xn = x.norm(), yn = y.norm();
  // |x| = sin∠(a, m): refuse (nearly) parallel vectors, as triad_nwu does.
  if (!(xn > 1e-3f) || !(yn > 0.0f)) return false;
  Mat3 r;
  r.col(0) = x / xn;
  r.col(1) = y / yn;
  r.col(2) = z;
  // The example code's matrix → quaternion: magnitudes from the diagonal, signs from the
  // off-diagonal differences (w ≥ 0). Clamp at 0 against rounding below zero.
  const auto root = [](float v) { return std::sqrt(v > 0.0f ? v : 0.0f); };
  Quat out(root((1.0f + r(0, 0) + r(1, 1) + r(2, 2)) / 4.0f),
           std::copysign(root((1.0f + r(0, 0) - r(1, 1) - r(2, 2)) / 4.0f), r(2, 1) - r(1, 2)),
           std::copysign(root((1.0f - r(0, 0) + r(1, 1) - r(2, 2)) / 4.0f), r(0, 2) - r(2, 0)),
           std::copysign(root((1.0f - r(0, 0) - r(1, 1) + r(2, 2)) / 4.0f), r(1, 0) - r(0, 1)));
  const float n = out.norm();
  if (!std::isfinite(n) || !(n > 0.0f)) return false;
  // Not renormalised: the example code hands this quaternion to the filter as it is.
  q = out;
  return true;
}

bool Gda::try_initialise(const MargSample& s, bool acc_ok, bool mag_ok) {
  if (!acc_ok || !mag_ok) return false;
  if (!s.mag_fresh && !settings_.use_stale_mag) return false;
  Quat q0;
  const bool ok = settings_.init == GdaInit::BroadExample ? broad_example_init(s.acc, s.mag, q0)
                                                          : triad_nwu<float>(s.acc, s.mag, q0);
  if (!ok) return false;
  q_ = q0;
  bias_ = Vec3::Zero();
  initialised_ = true;
  return true;
}

UpdateStatus Gda::update(const MargSample& in) {
  ++counters_.samples;
  diag_ = GdaDiagnostics{};
  // A channel beyond any chip's output becomes an invalid reading (marg/plausibility.hpp).
  MargSample s = in;
  if (settings_.max_gyro_rad_s > 0.0f || settings_.max_acc_m_s2 > 0.0f || settings_.max_mag_uT > 0.0f)
    diag_.flags |= screen_implausible(s, settings_.max_gyro_rad_s, settings_.max_acc_m_s2,
                                      settings_.max_mag_uT, counters_.implausible);

  const bool acc_ok = usable(s.acc);
  const bool mag_ok = usable(s.mag);
  if (!acc_ok) diag_.flags |= flag::kAccInvalid | flag::kAccRejected;
  if (!mag_ok) diag_.flags |= flag::kMagInvalid | flag::kMagRejected;
  if (!s.mag_fresh) diag_.flags |= flag::kMagStale;

  if (!initialised_) {
    if (try_initialise(s, acc_ok, mag_ok)) {
      clock_.anchor(s.t_us);
      ++counters_.advanced;
      diag_.flags &= static_cast<std::uint16_t>(~(flag::kAccRejected | flag::kMagRejected));
      return diag_.status = UpdateStatus::Initialised;
    }
    ++counters_.waiting_for_init;
    return diag_.status = UpdateStatus::WaitingForInit;
  }

  const auto max_dt_us = static_cast<std::int64_t>(settings_.max_dt_s * 1e6f);
  std::int64_t dt_us = 0;
  const UpdateStatus ts = clock_.step(s.t_us, max_dt_us, s.gyr.allFinite(), dt_us);
  if (ts != UpdateStatus::Ok) {
    ++(ts == UpdateStatus::BadTime ? counters_.bad_time : counters_.bad_gyro);
    return diag_.status = ts;
  }
  const float dt = static_cast<float>(dt_us) * 1e-6f;
  diag_.dt_s = dt;

  // Which sensors correct: x-io's rule (no accelerometer → gyro only; no magnetometer → the
  // IMU form, gravity only), with non-finite and stale values treated as missing.
  const bool use_mag = acc_ok && mag_ok && (s.mag_fresh || settings_.use_stale_mag);
  if (mag_ok && !use_mag) diag_.flags |= flag::kMagRejected;
  if (diag_.flags & flag::kAccRejected) ++counters_.acc_rejected;
  if (diag_.flags & flag::kMagRejected) ++counters_.mag_rejected;

  Quat qdot_e = Quat::Zero();
  if (acc_ok) {
    Eigen::Vector4f grad = Eigen::Vector4f::Zero();
    const Vec3 a = s.acc / s.acc.norm();
    add_gradient(q_, 0.0f, 1.0f, a, grad);
    if (use_mag) {
      const Vec3 m = s.mag / s.mag.norm();
      const Vec3 h = rotate_to_earth<float>(q_, m);
      float bx = std::sqrt(h[0] * h[0] + h[1] * h[1]);
      float bz = h[2];
      if (settings_.field == GdaFieldReference::XioHalfLength) {
        bx *= 0.5f;
        bz *= 0.5f;
      }
      add_gradient(q_, bx, bz, m, grad);
    }
    const float n = grad.norm();
    diag_.gradient_norm = std::isfinite(n) ? n : 0.0f;
    if (std::isfinite(n) && n > kTinyGradient) qdot_e = grad / n;
  }

  // Gyro bias drift compensation (eq. 47–49), from the same q the gradient was taken at.
  if (settings_.zeta > 0.0f) {
    const Quat we = 2.0f * quat_mul<float>(quat_conj<float>(q_), qdot_e);
    for (int i = 0; i < 3; ++i)
      bias_[i] = clampf(bias_[i] + settings_.zeta * we[i + 1] * dt, settings_.max_bias_rad_s);
  }
  const Vec3 wc = s.gyr - bias_;
  const Quat qdot = 0.5f * quat_mul<float>(q_, quat_pure<float>(wc)) - settings_.beta * qdot_e;
  const Quat q_new = q_ + qdot * dt;
  const float qn = q_new.norm();
  if (std::isfinite(qn) && qn > 0.0f) q_ = q_new / qn;  // else keep the previous state

  ++counters_.advanced;
  return diag_.status = UpdateStatus::Ok;
}

}  // namespace marg
