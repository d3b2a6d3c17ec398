// Gyro bias from a still window (see gyro.hpp).
#include "calib/gyro.hpp"

#include <cmath>

namespace calib {
namespace {

bool finite3(const V3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

float angle_between(const V3& a, const V3& b) {
  const float c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  const float cn = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
  const float d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  return std::atan2(cn, d);
}

}  // namespace

const char* to_string(GyroRefusal r) {
  switch (r) {
    case GyroRefusal::None: return "ok";
    case GyroRefusal::Collecting: return "collecting";
    case GyroRefusal::GyroNoisy: return "not-still-gyro";
    case GyroRefusal::AccNoisy: return "not-still-accelerometer";
    case GyroRefusal::NoGravity: return "no-gravity";
    case GyroRefusal::Turned: return "turned";
    case GyroRefusal::BiasTooLarge: return "bias-too-large";
    case GyroRefusal::BadSamples: return "bad-samples";
  }
  return "?";
}

void GyroCalibrator::reset() {
  t0_ = t_last_ = 0;
  started_ = done_ = bad_ = false;
  w0_ = a0_ = a_first_ = a_last_ = m_first_ = m_last_ = V3{};
  for (int i = 0; i < 3; ++i) sw_[i] = sww_[i] = sa_[i] = saa_[i] = 0.0f;
  n_ = n_first_ = n_last_ = nm_first_ = nm_last_ = 0;
}

bool GyroCalibrator::add(std::uint64_t t_us, const V3& w, const V3& a, const V3* m) {
  if (done_) return true;
  if (!finite3(w) || !finite3(a) || (m != nullptr && !finite3(*m))) {
    bad_ = true;
    return false;
  }
  if (!started_) {
    started_ = true;
    t0_ = t_us;
    w0_ = w;
    a0_ = a;
  }
  if (t_us < t_last_) {  // time went backwards: the window is not trustworthy
    bad_ = true;
  }
  t_last_ = t_us;
  const float T = s_.duration_s * 1e6f;
  const float el = static_cast<float>(t_us - t0_);
  for (int i = 0; i < 3; ++i) {
    const float dw = w[i] - w0_[i], da = a[i] - a0_[i];
    sw_[i] += dw;
    sww_[i] += dw * dw;
    sa_[i] += da;
    saa_[i] += da * da;
  }
  ++n_;
  if (el < T / 3.0f) {
    for (int i = 0; i < 3; ++i) a_first_[i] += a[i];
    ++n_first_;
    if (m != nullptr) {
      for (int i = 0; i < 3; ++i) m_first_[i] += (*m)[i];
      ++nm_first_;
    }
  } else if (el >= 2.0f * T / 3.0f) {
    for (int i = 0; i < 3; ++i) a_last_[i] += a[i];
    ++n_last_;
    if (m != nullptr) {
      for (int i = 0; i < 3; ++i) m_last_[i] += (*m)[i];
      ++nm_last_;
    }
  }
  if (el >= T) done_ = true;
  return done_;
}

float GyroCalibrator::progress() const {
  if (!started_) return 0.0f;
  const float p = static_cast<float>(t_last_ - t0_) / (s_.duration_s * 1e6f);
  return p > 1.0f ? 1.0f : p;
}

GyroResult GyroCalibrator::result() const {
  GyroResult r;
  r.samples = n_;
  r.duration_s = started_ ? static_cast<float>(t_last_ - t0_) * 1e-6f : 0.0f;
  if (n_ == 0) return r;
  const float n = static_cast<float>(n_);
  float acc_var_max = 0.0f, a_mean[3];
  for (int i = 0; i < 3; ++i) {
    const float mw = sw_[i] / n;
    r.bias_rad_s[i] = w0_[i] + mw;
    const float vw = sww_[i] / n - mw * mw;
    r.std_rad_s[i] = std::sqrt(vw > 0.0f ? vw : 0.0f);
    const float ma = sa_[i] / n;
    a_mean[i] = a0_[i] + ma;
    const float va = saa_[i] / n - ma * ma;
    acc_var_max = va > acc_var_max ? va : acc_var_max;
  }
  r.acc_std_m_s2 = std::sqrt(acc_var_max);
  if (n_first_ > 0 && n_last_ > 0) r.acc_turn_rad = angle_between(a_first_, a_last_);
  if (nm_first_ > 0 && nm_last_ > 0) r.mag_turn_rad = angle_between(m_first_, m_last_);
  if (!done_) return r;  // still Collecting
  const float an = std::sqrt(a_mean[0] * a_mean[0] + a_mean[1] * a_mean[1] + a_mean[2] * a_mean[2]);
  if (bad_) r.refusal = GyroRefusal::BadSamples;
  else if (r.std_rad_s[0] > s_.max_gyro_std_rad_s || r.std_rad_s[1] > s_.max_gyro_std_rad_s ||
           r.std_rad_s[2] > s_.max_gyro_std_rad_s)
    r.refusal = GyroRefusal::GyroNoisy;
  else if (r.acc_std_m_s2 > s_.max_acc_std_m_s2) r.refusal = GyroRefusal::AccNoisy;
  else if (std::fabs(an - s_.g_m_s2) > s_.g_tolerance_m_s2) r.refusal = GyroRefusal::NoGravity;
  else if (r.acc_turn_rad > s_.max_turn_rad || r.mag_turn_rad > s_.max_turn_rad) r.refusal = GyroRefusal::Turned;
  else if (std::fabs(r.bias_rad_s[0]) > s_.max_bias_rad_s || std::fabs(r.bias_rad_s[1]) > s_.max_bias_rad_s ||
           std::fabs(r.bias_rad_s[2]) > s_.max_bias_rad_s)
    r.refusal = GyroRefusal::BiasTooLarge;
  else r.refusal = GyroRefusal::None;
  return r;
}

}  // namespace calib
