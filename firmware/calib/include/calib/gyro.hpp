// Gyro zero-rate bias from a still period, for offsets up to ±max_bias (default 12°/s; the
// rest detector's own tracking covers only ±2°/s). Stillness is checked three ways, because
// a constant rotation and a bias look the same to the gyro: the gyro's own noise, the
// accelerometer's noise and norm, and the turn of the accelerometer and (when given) the
// magnetometer direction between the first and the last third of the window. A turn about the
// vertical leaves the accelerometer still but turns the field.
// Memory: sums only (sizeof ≈ 150 B); work per sample: a few dozen float operations.
#pragma once

#include <cstdint>

#include "calib/vec.hpp"

namespace calib {

enum class GyroRefusal : std::uint8_t {
  None = 0,
  Collecting,     ///< the window is not complete yet
  GyroNoisy,      ///< gyro std above max_gyro_std: the board moved
  AccNoisy,       ///< accelerometer std above max_acc_std: shaken
  NoGravity,      ///< |a| not within g ± g_tolerance: falling, or not an accelerometer
  Turned,         ///< accelerometer or field direction turned by more than max_turn
  BiasTooLarge,   ///< |bias| on an axis above max_bias: chip fault or not still
  BadSamples,     ///< non-finite samples in the window
};
[[nodiscard]] const char* to_string(GyroRefusal r);

struct GyroSettings {
  float duration_s = 3.0f;
  float max_gyro_std_rad_s = 0.0087f;   ///< 0.5°/s per axis
  float max_acc_std_m_s2 = 0.1f;
  float g_m_s2 = 9.80665f;
  float g_tolerance_m_s2 = 1.5f;
  float max_turn_rad = 0.0087f;         ///< 0.5° between the first and last third
  float max_bias_rad_s = 0.2094f;       ///< 12°/s
};

struct GyroResult {
  GyroRefusal refusal = GyroRefusal::Collecting;
  V3 bias_rad_s;
  V3 std_rad_s;           ///< per-axis sample std in the window
  float acc_std_m_s2 = 0.0f;
  float acc_turn_rad = 0.0f;
  float mag_turn_rad = -1.0f;  ///< −1: no magnetometer given
  std::uint32_t samples = 0;
  float duration_s = 0.0f;
  [[nodiscard]] bool ok() const { return refusal == GyroRefusal::None; }
};

class GyroCalibrator {
 public:
  explicit GyroCalibrator(const GyroSettings& s = {}) : s_(s) { reset(); }
  void reset();
  /// One sample; returns true once the window is complete (then result() is final and
  /// further samples are ignored until reset()). mag may be nullptr.
  bool add(std::uint64_t t_us, const V3& gyr_rad_s, const V3& acc_m_s2, const V3* mag_uT = nullptr);
  [[nodiscard]] bool done() const { return done_; }
  [[nodiscard]] float progress() const;  ///< 0..1 of the window
  [[nodiscard]] GyroResult result() const;
  [[nodiscard]] const GyroSettings& settings() const { return s_; }

 private:
  GyroSettings s_;
  std::uint64_t t0_ = 0, t_last_ = 0;
  bool started_ = false, done_ = false, bad_ = false;
  V3 w0_, a0_;
  float sw_[3] = {}, sww_[3] = {};  // sums of (w − w0), (w − w0)² (small: float is enough)
  float sa_[3] = {}, saa_[3] = {};
  V3 a_first_, a_last_, m_first_, m_last_;  // sums over the first / last third
  std::uint32_t n_ = 0, n_first_ = 0, n_last_ = 0, nm_first_ = 0, nm_last_ = 0;
};

}  // namespace calib
