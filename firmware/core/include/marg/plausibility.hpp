// The plausibility gate every core shares: a reading beyond what any chip could report is
// not a measurement, so it never reaches a filter's state. AGOF applies it inside its update
// (AgofSettings::max_*, float_bits comparisons); the baselines (GDA, FQA, KF) screen each
// sample with screen_implausible() before anything else: the same bounds, the same
// comparison, the same outcome.
#pragma once

#include <cstdint>

#include "marg/conventions.hpp"
#include "marg/float_bits.hpp"
#include "marg/sample.hpp"

namespace marg {

/// Default bounds per axis: 75 rad/s ≈ 4300 °/s (above any MEMS gyro's full scale), 400 m/s²
/// ≈ 41 g, 5000 µT ≈ the AK09916's full scale.
inline constexpr float kPlausibleGyroRadS = 75.0f;
inline constexpr float kPlausibleAccMs2 = 400.0f;
inline constexpr float kPlausibleMagUt = 5000.0f;

/// The plausibility limit of one channel: the bound, at most 1.25× a known full scale (room
/// for calibration gains); ≤ 0 = none. Shared with to_fixed() so every core draws the same line.
[[nodiscard]] inline float plausible_limit(float range, float bound) {
  const float r = range > 0.0f ? 1.25f * range : 0.0f;
  if (bound <= 0.0f) return r;
  return (r > 0.0f && r < bound) ? r : bound;
}

/// Samples whose channel was beyond its bound, per channel.
struct ImplausibleCounters {
  std::uint32_t gyro = 0;
  std::uint32_t acc = 0;
  std::uint32_t mag = 0;
};

/// Replaces each channel of s beyond its bound (per axis; ≤ 0 = no bound; no full scale known,
/// so the bound alone) by NaN, which every core already treats as an invalid reading (a gyro:
/// the sample is skipped, BadGyro; an accelerometer or magnetometer: rejected as invalid),
/// counts it, and returns flag::kImplausible if any channel was.
[[nodiscard]] inline std::uint16_t screen_implausible(MargSample& s, float max_gyro_rad_s, float max_acc_m_s2,
                                                      float max_mag_uT, ImplausibleCounters& c) {
  constexpr float kNaN = __builtin_nanf("");
  std::uint16_t flags = 0;
  const auto screen = [&](Vec3& v, float bound, std::uint32_t& n) {
    // The AGOF core's own test (agof.cpp): finite, and the largest |v_i| above the limit.
    const std::uint32_t m = float_bits::max_abs_bits(v);
    if (m < float_bits::kInf && m > float_bits::limit_bits(plausible_limit(0.0f, bound))) {
      v = Vec3::Constant(kNaN);
      ++n;
      flags = flag::kImplausible;
    }
  };
  screen(s.gyr, max_gyro_rad_s, c.gyro);
  screen(s.acc, max_acc_m_s2, c.acc);
  screen(s.mag, max_mag_uT, c.mag);
  return flags;
}

}  // namespace marg
