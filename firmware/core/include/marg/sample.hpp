// The sample every filter core consumes, and the outcome codes every core returns.
// Units SI (rad/s, m/s², µT); the time stamp is a monotonic clock in microseconds so the MCU
// never needs doubles for time and Δt comes from stamps, never from an assumed rate.
#pragma once

#include <cstdint>

#include "marg/conventions.hpp"

namespace marg {

struct MargSample {
  std::int64_t t_us = 0;  ///< monotonic time stamp, µs
  Vec3 gyr = Vec3::Zero();  ///< angular rate, rad/s, sensor frame
  Vec3 acc = Vec3::Zero();  ///< specific force, m/s², sensor frame (+g up at rest)
  Vec3 mag = Vec3::Zero();  ///< magnetic field, µT, sensor frame
  bool mag_fresh = true;    ///< false when the magnetometer has not produced a new value
};

/// What an update did with a sample. Anything but Ok/Initialised means the orientation was
/// not advanced by this sample; the reason is in the code (and counted in diagnostics).
enum class UpdateStatus : std::uint8_t {
  Ok = 0,           ///< state advanced (individual sensors may still be rejected: see flags)
  Initialised,      ///< this sample set the initial orientation
  WaitingForInit,   ///< no valid accelerometer/magnetometer pair yet; nothing estimated
  BadTime,          ///< Δt ≤ 0 or above the configured limit: not integrated, clock re-anchored
  BadGyro,          ///< gyro non-finite: sample skipped
};

[[nodiscard]] constexpr const char* to_string(UpdateStatus s) {
  switch (s) {
    case UpdateStatus::Ok: return "ok";
    case UpdateStatus::Initialised: return "initialised";
    case UpdateStatus::WaitingForInit: return "waiting-for-init";
    case UpdateStatus::BadTime: return "bad-time";
    case UpdateStatus::BadGyro: return "bad-gyro";
  }
  return "?";
}

[[nodiscard]] constexpr bool advanced(UpdateStatus s) {
  return s == UpdateStatus::Ok || s == UpdateStatus::Initialised;
}

/// The time-step rule the float cores share: Δt comes from the stamps. A Δt ≤ 0 or above the
/// limit is not integrated and re-anchors the clock (one bad stamp costs one sample, not every
/// sample after it); a non-finite gyro keeps the anchor, so the next good sample integrates
/// across the gap (bounded by the same limit).
class SampleClock {
 public:
  void reset() { have_ = false; }
  /// Starts counting at t_us (the initialising sample).
  void anchor(std::int64_t t_us) {
    last_us_ = t_us;
    have_ = true;
  }
  /// Ok with dt_us set and the clock advanced, or BadTime / BadGyro (dt_us = 0).
  [[nodiscard]] UpdateStatus step(std::int64_t t_us, std::int64_t max_dt_us, bool gyro_ok,
                                  std::int64_t& dt_us) {
    dt_us = have_ ? t_us - last_us_ : 0;
    if (dt_us <= 0 || dt_us > max_dt_us) {
      dt_us = 0;
      anchor(t_us);
      return UpdateStatus::BadTime;
    }
    if (!gyro_ok) {
      dt_us = 0;
      return UpdateStatus::BadGyro;
    }
    last_us_ = t_us;
    return UpdateStatus::Ok;
  }

 private:
  std::int64_t last_us_ = 0;
  bool have_ = false;
};

/// Per-sensor outcome bits of one update (a sensor can be unusable for several reasons).
namespace flag {
constexpr std::uint16_t kAccRejected = 1u << 0;    ///< accelerometer not used this update
constexpr std::uint16_t kMagRejected = 1u << 1;    ///< magnetometer not used this update
constexpr std::uint16_t kAccInvalid = 1u << 2;     ///< non-finite, zero or saturated reading
constexpr std::uint16_t kMagInvalid = 1u << 3;     ///< non-finite, zero or saturated reading
constexpr std::uint16_t kAccDisturbed = 1u << 4;   ///< norm outside its gate (linear accel.)
constexpr std::uint16_t kMagDisturbed = 1u << 5;   ///< norm or dip outside its gate
constexpr std::uint16_t kMagStale = 1u << 6;       ///< magnetometer had no new value
constexpr std::uint16_t kGyroSaturated = 1u << 7;  ///< a gyro axis at its full-scale limit
constexpr std::uint16_t kStartup = 1u << 8;        ///< start-up gain in force
constexpr std::uint16_t kSolveFailed = 1u << 9;    ///< GN system (JᵀJ + qqᵀ) not positive definite: no correction
constexpr std::uint16_t kRejectTimeout = 1u << 10; ///< a sensor rejected too long was re-admitted
constexpr std::uint16_t kAtRest = 1u << 11;        ///< rest detector active
constexpr std::uint16_t kImplausible = 1u << 12;   ///< a channel beyond its plausibility bound: kept out of every state
constexpr std::uint16_t kImuOnly = 1u << 13;       ///< no field reference in use: heading is gyro-only (6D)
constexpr std::uint16_t kRecovering = 1u << 14;    ///< re-converging after a large persistent disagreement
}  // namespace flag

}  // namespace marg
