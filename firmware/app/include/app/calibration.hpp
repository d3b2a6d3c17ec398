// Sensor calibration applied between the drivers and the filter core, and its persistent
// form in hal::Storage (a framed, CRC-checked, versioned record).
//   gyro:  ω_c = ω − b_g
//   accel: a_c = diag(k_a) (a − o_a)
//   mag:   m_c = S (m − h)      (hard iron h, soft iron S, row-major)
#pragma once

#include <cstddef>
#include <cstdint>

#include "drivers/sensor.hpp"
#include "hal/storage.hpp"

namespace app {

struct Calibration {
  float gyro_bias_rad_s[3] = {0.0f, 0.0f, 0.0f};
  float acc_offset_m_s2[3] = {0.0f, 0.0f, 0.0f};
  float acc_scale[3] = {1.0f, 1.0f, 1.0f};
  float mag_hard_iron_uT[3] = {0.0f, 0.0f, 0.0f};
  float mag_soft_iron[9] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f};

  [[nodiscard]] static Calibration identity() { return Calibration{}; }

  static constexpr std::uint16_t kVersion = 1;
  static constexpr std::size_t kFloats = 3 + 3 + 3 + 3 + 9;
  static constexpr std::size_t kBytes = kFloats * 4;
  static_assert(kBytes <= hal::record::kMaxPayload, "calibration record too large");

  void serialise(std::uint8_t (&out)[kBytes]) const;
  /// False when a value is not finite or a scale is not positive (then *this is unchanged).
  [[nodiscard]] bool deserialise(const std::uint8_t (&in)[kBytes]);

  [[nodiscard]] drivers::Vec3f gyro(const drivers::Vec3f& w) const;
  [[nodiscard]] drivers::Vec3f acc(const drivers::Vec3f& a) const;
  [[nodiscard]] drivers::Vec3f mag(const drivers::Vec3f& m) const;
};

/// Ok, or NotFound (blank), Corrupt (CRC/length/values), WrongId (other version), or a
/// storage error; on anything but Ok, cal is left untouched.
[[nodiscard]] hal::Status load_calibration(hal::Storage& st, Calibration& cal);
[[nodiscard]] hal::Status store_calibration(hal::Storage& st, const Calibration& cal);
/// Blanks the record (0xFF, as erased flash): the next load finds NotFound.
[[nodiscard]] hal::Status erase_calibration(hal::Storage& st);

}  // namespace app
