// Online magnetometer offset from the gyro: see mag_offset.hpp.
#include "marg/mag_offset.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "marg/float_bits.hpp"

namespace marg {

float MagOffset::cos_sq_half(float angle_rad) {
  const float c = std::cos(0.5f * angle_rad);
  return c * c;
}

void MagOffset::reset() {
  q_rel_ = quat_identity<float>();
  m_then_ = Vec3::Zero();
  have_then_ = false;
  pair_t_ = since_pair_ = 0.0f;
  h_ = Mat3::Zero();
  r_ = Vec3::Zero();
  yy_ = n_ = 0.0f;
  misfits_ = zero_fits_ = 0;
  solution_ = offset_ = Vec3::Zero();
  locked_ = false;
  last_info_ = last_residual_ = 0.0f;
  counters_ = MagOffsetCounters{};
  ++changes_;
}

void MagOffset::restart(const Vec3& mag, bool usable) {
  q_rel_ = quat_identity<float>();
  pair_t_ = 0.0f;
  have_then_ = usable;
  if (usable) m_then_ = mag;
}

void MagOffset::update(const Vec3& w, float dt, const Vec3& mag, bool mag_usable) {
  // float_bits: the same tests as allFinite() and isfinite(), in integer instructions.
  const bool usable = mag_usable && float_bits::finite(mag);
  if (!(dt > 0.0f) || !float_bits::finite(dt) || !float_bits::finite(w)) {
    // A gap in the gyro: the rotation since the pair began is unknown.
    if (have_then_) ++counters_.pairs_dropped;
    restart(mag, usable);
    return;
  }
  since_pair_ += dt;
  // Bounded step of the offset in use toward the accepted solution.
  if (locked_) {
    const Vec3 d = solution_ - offset_;
    const float step = s_.max_rate_uT_s * dt, dn = d.norm();
    offset_ += dn > step ? Vec3((step / dn) * d) : d;
    ++changes_;
  }
  if (!have_then_) {
    restart(mag, usable);
    return;
  }
  // q_rel ← q_rel ⊗ [1, ω Δt/2]: the sensor frame's rotation since the pair's first sample.
  const Vec3 th = (0.5f * dt) * w;
  q_rel_ = quat_mul<float>(q_rel_, Quat(1.0f, th[0], th[1], th[2]));
  pair_t_ += dt;
  const float qq = q_rel_.squaredNorm();
  if (!std::isfinite(qq)) {
    ++counters_.pairs_dropped;
    restart(mag, usable);
    return;
  }
  // Angle ≥ min: cos²(θ/2) = w²/|q|² ≤ cos²(min/2).
  const bool turned = q_rel_[0] * q_rel_[0] <= cos2_half_min_ * qq;
  if (usable && turned) {
    add_pair(mag);
    restart(mag, true);
  } else if (pair_t_ >= s_.max_pair_s) {
    ++counters_.pairs_dropped;  // too slow: gyro drift would dominate the equation
    restart(mag, usable);
  }
}

void MagOffset::add_pair(const Vec3& mag) {
  // P carries a vector fixed in the earth from the first sample's sensor frame to this one's.
  const Mat3 p = rotation_matrix<float>(Quat(q_rel_ / std::sqrt(q_rel_.squaredNorm()))).transpose();
  const Mat3 a = Mat3::Identity() - p;
  const Vec3 y = mag - p * m_then_;
  if (locked_) {
    // A pair far off the accepted solution: the offset may have changed (a magnet put on or
    // taken off). After max_misfits such pairs in a row the old equations are dropped, so the
    // fit follows the new offset within a few pairs rather than after τ; if those pairs all
    // fit no offset at all (the sensor's own calibration: the magnet is gone), the solution
    // returns to zero at once.
    const float tol = s_.misfit_factor * s_.max_residual_uT;
    const bool misfit = (y - a * solution_).norm() > tol;
    misfits_ = misfit ? misfits_ + 1 : 0;
    zero_fits_ = misfit && y.norm() <= tol ? zero_fits_ + 1 : 0;
    if (misfits_ >= s_.max_misfits) {
      h_ = Mat3::Zero();
      r_ = Vec3::Zero();
      yy_ = n_ = 0.0f;
      if (zero_fits_ >= s_.max_misfits) solution_ = Vec3::Zero();
      misfits_ = zero_fits_ = 0;
      ++counters_.restarts;
    }
  }
  const float lambda = std::exp(-since_pair_ / s_.tau_s);
  since_pair_ = 0.0f;
  h_ = lambda * h_ + a.transpose() * a;
  r_ = lambda * r_ + a.transpose() * y;
  yy_ = lambda * yy_ + y.squaredNorm();
  n_ = lambda * n_ + 1.0f;
  ++counters_.pairs;
  ++counters_.solves;
  Eigen::SelfAdjointEigenSolver<Mat3> eig;
  eig.computeDirect(h_, Eigen::EigenvaluesOnly);
  last_info_ = eig.eigenvalues()[0];  // ascending
  if (!(last_info_ >= s_.min_info)) {
    ++counters_.ill_conditioned;
    return;
  }
  const Vec3 b = h_.ldlt().solve(r_);
  // Σ|y − A b|² = Σ|y|² − 2 bᵀ Σ Aᵀy + bᵀ (Σ AᵀA) b
  const float ss = yy_ - 2.0f * b.dot(r_) + b.dot(h_ * b);
  last_residual_ = std::sqrt(std::fmax(ss, 0.0f) / n_);
  if (!b.allFinite() || !(last_residual_ <= s_.max_residual_uT) || !(b.norm() <= s_.max_offset_uT)) {
    ++counters_.inconsistent;
    return;
  }
  // Below what this estimate can tell from calibration residue (soft iron, gyro scale) the
  // solution is taken as no offset, so that a sensor without one does not wander.
  if (b.norm() < s_.min_offset_uT) ++counters_.below_min;
  solution_ = b.norm() < s_.min_offset_uT ? Vec3::Zero() : b;
  locked_ = true;
  ++counters_.accepted;
}

}  // namespace marg
