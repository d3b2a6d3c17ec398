// Sensor calibration applied between the drivers and the filter core, and its persistent
// form: a versioned record in the A/B power-loss-safe slots of calib/ab_store.hpp.
// Mounting alignment comes first (R_imu, R_mag: chip axes → board axes), then:
//   gyro:  ω_c = R_imu ω − b_g
//   accel: a_c = diag(k_a) (R_imu a − o_a)
//   mag:   m_c = S (R_mag m − h)      (hard iron h, soft iron S, row-major)
// so every calibration term is in board axes; set the mounting before calibrating.
#pragma once

#include <cstddef>
#include <cstdint>

#include "drivers/sensor.hpp"
#include "hal/span.hpp"
#include "hal/storage.hpp"

namespace app {

struct Calibration {
  float gyro_bias_rad_s[3] = {0.0f, 0.0f, 0.0f};
  float acc_offset_m_s2[3] = {0.0f, 0.0f, 0.0f};
  float acc_scale[3] = {1.0f, 1.0f, 1.0f};
  float mag_hard_iron_uT[3] = {0.0f, 0.0f, 0.0f};
  float mag_soft_iron[9] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f};
  float imu_mount[9] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f};
  float mag_mount[9] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f};
  /// Which parts were calibrated (kGyro | kAcc | kMag | kMount); 0 for identity.
  std::uint32_t parts = 0;
  /// When it was made: seconds of the node clock set by `time set` (0: unknown).
  std::uint32_t created_s = 0;
  /// Quality of the magnetometer fit it came from (0 when none).
  float mag_coverage = 0.0f, mag_residual_uT = 0.0f, mag_field_uT = 0.0f, mag_dip_deg = 0.0f;

  static constexpr std::uint32_t kGyro = 1u, kAcc = 2u, kMag = 4u, kMount = 8u;

  [[nodiscard]] static Calibration identity() { return Calibration{}; }

  static constexpr std::uint16_t kVersion = 2;
  static constexpr std::uint16_t kVersionV1 = 1;        ///< still loaded (no mounting, no metadata)
  static constexpr std::size_t kBytesV1 = (3 + 3 + 3 + 3 + 9) * 4;
  static constexpr std::size_t kBytes = kBytesV1 + (9 + 9) * 4 + 4 + 4 + 4 * 4;
  static_assert(kBytes <= hal::record::kMaxPayload, "calibration record too large");

  void serialise(std::uint8_t (&out)[kBytes]) const;
  /// Parses a payload of the given record version (1 or 2). False when the version or length
  /// is wrong, a value is not finite, a scale is not positive or a mounting is no rotation;
  /// then *this is unchanged.
  [[nodiscard]] bool deserialise(std::uint16_t version, hal::ConstBytes in);

  [[nodiscard]] drivers::Vec3f gyro(const drivers::Vec3f& w) const;
  [[nodiscard]] drivers::Vec3f acc(const drivers::Vec3f& a) const;
  [[nodiscard]] drivers::Vec3f mag(const drivers::Vec3f& m) const;
  /// Mounting alone (what the calibrators are fed: board axes, not yet calibrated).
  [[nodiscard]] drivers::Vec3f mount_imu(const drivers::Vec3f& v) const;
  [[nodiscard]] drivers::Vec3f mount_mag(const drivers::Vec3f& v) const;
};

/// The loader as a pure function of the two slots' bytes (what the fuzzer drives): Ok, or
/// NotFound (blank or erased), Corrupt (torn/invalid), WrongId (unknown version); on
/// anything but Ok, cal is untouched.
[[nodiscard]] hal::Status parse_calibration(hal::ConstBytes slot_a, hal::ConstBytes slot_b, Calibration& cal);

/// Ok, or NotFound (blank or erased), Corrupt (CRC/length/values), WrongId (other version),
/// or a storage error; on anything but Ok, cal is left untouched. seq: the record's sequence.
[[nodiscard]] hal::Status load_calibration(hal::Storage& st, Calibration& cal, std::uint32_t* seq = nullptr);
/// Power-loss safe: the previous record stays loadable until this one is complete.
[[nodiscard]] hal::Status store_calibration(hal::Storage& st, const Calibration& cal);
/// Power-loss safe erase (a tombstone record): afterwards load gives NotFound.
[[nodiscard]] hal::Status erase_calibration(hal::Storage& st);

}  // namespace app
