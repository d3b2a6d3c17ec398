// KF float core (multiplicative EKF, attitude + gyro bias error state), see kf.hpp.
#include "marg/kf.hpp"

#include <Eigen/Cholesky>
#include <cmath>

namespace marg {
namespace {

constexpr float kVarFloor = 1e-12f;  // diagonal floor of P: keeps it positive in float
constexpr float kVarCeil = 10.0f;    // and bounded (rad², (rad/s)²): beyond this it means nothing

using Vec6 = Eigen::Matrix<float, 6, 1>;

/// Finite, non-zero, and its squared norm neither under- nor overflows float.
bool usable(const Vec3& v) {
  const float n2 = v.squaredNorm();
  return v.allFinite() && n2 > 0.0f && std::isfinite(n2);
}

float clampf(float v, float lim) { return v > lim ? lim : (v < -lim ? -lim : v); }

Mat3 skew(const Vec3& v) {
  Mat3 s;
  s << 0.0f, -v[2], v[1], v[2], 0.0f, -v[0], -v[1], v[0], 0.0f;
  return s;
}

/// exp of a rotation vector θ (rad) as a unit quaternion.
Quat quat_exp(const Vec3& theta) {
  const float a = theta.norm();
  if (a < 1e-6f) {
    const Quat q(1.0f, 0.5f * theta[0], 0.5f * theta[1], 0.5f * theta[2]);
    return q / q.norm();
  }
  const float s = std::sin(0.5f * a) / a;
  return Quat(std::cos(0.5f * a), s * theta[0], s * theta[1], s * theta[2]);
}

}  // namespace

KfSettings KfSettings::typical_mems() { return KfSettings{}; }

KfSettings KfSettings::datasheet() {
  KfSettings s;
  s.acc_noise_m_s2 = 0.05f;
  s.mag_noise_uT = 0.5f;
  return s;
}

Kf::Kf(const KfSettings& settings) : settings_(settings) { reset(); }

void Kf::init_covariance() {
  p_ = Mat6::Zero();
  const float sa = settings_.init_attitude_sigma_rad, sb = settings_.init_bias_sigma_rad_s;
  p_.diagonal() << sa * sa, sa * sa, sa * sa, sb * sb, sb * sb, sb * sb;
  condition_covariance();
}

void Kf::reset() {
  q_ = quat_identity<float>();
  bias_ = Vec3::Zero();
  init_covariance();
  g_norm_ = 9.81f;
  clock_.reset();
  initialised_ = false;
  diag_ = KfDiagnostics{};
  counters_ = KfCounters{};
}

void Kf::condition_covariance() {
  p_ = (0.5f * (p_ + p_.transpose())).eval();
  for (int i = 0; i < 6; ++i) {
    float& d = p_(i, i);
    if (!(d >= kVarFloor)) d = kVarFloor;  // also catches NaN
    if (d > kVarCeil) d = kVarCeil;
  }
}

void Kf::inject(const Vec6& dx) {
  q_ = quat_mul<float>(q_, quat_exp(dx.head<3>()));
  q_ /= q_.norm();
  for (int i = 0; i < 3; ++i)
    bias_[i] = clampf(bias_[i] + dx[3 + i], settings_.max_bias_rad_s);
}

void Kf::predict(const Vec3& gyr, float dt) {
  const Vec3 wc = gyr - bias_;
  q_ = quat_mul<float>(q_, quat_exp(wc * dt));
  q_ /= q_.norm();
  Mat6 phi = Mat6::Identity();
  phi.topLeftCorner<3, 3>() = Mat3::Identity() - skew(wc * dt);
  phi.topRightCorner<3, 3>() = -dt * Mat3::Identity();
  p_ = (phi * p_ * phi.transpose()).eval();
  constexpr float kScaleCorrelation_s = 1.0f;  // T of the scale-factor term, see kf.hpp
  const float ks = settings_.gyro_scale_error * wc.norm();
  const float qg = (settings_.gyro_noise_rad_s_sqrt_hz * settings_.gyro_noise_rad_s_sqrt_hz +
                    ks * ks * kScaleCorrelation_s) * dt;
  const float qb =
      settings_.gyro_bias_rw_rad_s2_sqrt_hz * settings_.gyro_bias_rw_rad_s2_sqrt_hz * dt;
  for (int i = 0; i < 3; ++i) {
    p_(i, i) += qg;
    p_(3 + i, 3 + i) += qb;
  }
  condition_covariance();
}

bool Kf::fuse_acc(const Vec3& acc) {
  const float an = acc.norm();
  const Vec3 z = acc / an;
  const Vec3 zhat = rotate_to_sensor<float>(q_, Vec3(0.0f, 0.0f, 1.0f));
  const float sigma =
      (settings_.acc_noise_m_s2 + settings_.acc_motion_gain * std::fabs(an - g_norm_)) / an;
  diag_.acc_sigma = sigma;
  Eigen::Matrix<float, 3, 6> h = Eigen::Matrix<float, 3, 6>::Zero();
  h.leftCols<3>() = skew(zhat);
  const Mat3 r = sigma * sigma * Mat3::Identity();
  const Mat3 s = h * p_ * h.transpose() + r;
  const Eigen::LLT<Mat3> llt(s);
  if (llt.info() != Eigen::Success) return false;
  // K = P Hᵀ S⁻¹, from S Kᵀ = H P (S and P symmetric).
  const Eigen::Matrix<float, 6, 3> k = llt.solve(h * p_).transpose();
  if (!k.allFinite()) return false;
  const Vec6 dx = k * (z - zhat);
  const Mat6 ikh = Mat6::Identity() - k * h;
  p_ = (ikh * p_ * ikh.transpose() + k * r * k.transpose()).eval();
  condition_covariance();
  inject(dx);
  return true;
}

bool Kf::fuse_mag(const Vec3& mag) {
  const Vec3 me = rotate_to_earth<float>(q_, mag);
  const float hn = std::sqrt(me[0] * me[0] + me[1] * me[1]);
  if (!(hn > 1e-3f * mag.norm())) return false;  // field (nearly) vertical: no heading
  const float innov = -std::atan2(me[1], me[0]);
  diag_.heading_innovation_rad = innov;
  const Vec3 zhat = rotate_to_sensor<float>(q_, Vec3(0.0f, 0.0f, 1.0f));
  Eigen::Matrix<float, 1, 6> h = Eigen::Matrix<float, 1, 6>::Zero();
  h.leftCols<3>() = zhat.transpose();
  const float sigma = settings_.mag_noise_uT / hn;
  const float r = sigma * sigma;
  const float s = (h * p_ * h.transpose())(0, 0) + r;
  if (!(s > 0.0f) || !std::isfinite(s)) return false;
  Vec6 k = p_ * h.transpose() / s;
  // Heading only: keep the attitude correction on the vertical axis.
  k.head<3>() = (zhat * zhat.transpose() * k.head<3>()).eval();
  if (!k.allFinite()) return false;
  const Vec6 dx = k * innov;
  const Mat6 ikh = Mat6::Identity() - k * h;
  p_ = (ikh * p_ * ikh.transpose() + r * k * k.transpose()).eval();
  condition_covariance();
  inject(dx);
  return true;
}

UpdateStatus Kf::update(const MargSample& in) {
  ++counters_.samples;
  diag_ = KfDiagnostics{};
  // A channel beyond any chip's output becomes an invalid reading (marg/plausibility.hpp).
  MargSample s = in;
  diag_.flags |= screen_implausible(s, settings_.max_gyro_rad_s, settings_.max_acc_m_s2,
                                    settings_.max_mag_uT, counters_.implausible);
  const bool acc_ok = usable(s.acc);
  const bool mag_ok = usable(s.mag);
  if (!acc_ok) diag_.flags |= flag::kAccInvalid | flag::kAccRejected;
  if (!mag_ok) diag_.flags |= flag::kMagInvalid | flag::kMagRejected;
  if (!s.mag_fresh) diag_.flags |= flag::kMagStale;

  if (!initialised_) {
    Quat q0;
    if (acc_ok && mag_ok && (s.mag_fresh || settings_.use_stale_mag) &&
        triad_nwu<float>(s.acc, s.mag, q0)) {
      q_ = q0;
      bias_ = Vec3::Zero();
      init_covariance();
      g_norm_ = settings_.gravity_m_s2 > 0.0f ? settings_.gravity_m_s2 : s.acc.norm();
      initialised_ = true;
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

  const Quat q_before = q_;
  const Vec3 b_before = bias_;
  const Mat6 p_before = p_;
  predict(s.gyr, dt);
  if (acc_ok && !fuse_acc(s.acc)) {
    diag_.flags |= flag::kAccRejected | flag::kSolveFailed;
    ++counters_.solve_failed;
  }
  const bool mag_use = mag_ok && (s.mag_fresh || settings_.use_stale_mag);
  if (mag_ok && !mag_use) diag_.flags |= flag::kMagRejected;
  if (mag_use && !fuse_mag(s.mag)) diag_.flags |= flag::kMagRejected;
  if (diag_.flags & flag::kAccRejected) ++counters_.acc_rejected;
  if (diag_.flags & flag::kMagRejected) ++counters_.mag_rejected;

  // The state can only go bad through arithmetic overflow (absurd inputs); never hand it on.
  if (!q_.allFinite() || !bias_.allFinite() || !p_.allFinite()) {
    q_ = q_before;
    bias_ = b_before;
    p_ = p_before;
    diag_.flags |= flag::kSolveFailed;
    ++counters_.solve_failed;
  }
  ++counters_.advanced;
  return diag_.status = UpdateStatus::Ok;
}

}  // namespace marg
