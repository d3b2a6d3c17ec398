// The two sensor roles the node application is written against (an accelerometer+gyro and
// a magnetometer), the reading types in SI units, and the per-driver counters. Each chip
// driver implements one role; the app never knows which part it talks to.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/status.hpp"

namespace drivers {

struct Vec3f {
  float x = 0.0f, y = 0.0f, z = 0.0f;
};

/// Everything a driver did that did not go to plan, counted (nothing fails silently).
struct DriverCounters {
  std::uint32_t transfers = 0;         ///< bus transfers attempted
  std::uint32_t bus_errors = 0;        ///< of which failed on the bus (NACK, timeout, ...)
  std::uint32_t not_ready = 0;         ///< reads that found no new data
  std::uint32_t config_mismatches = 0; ///< periodic checks that found the chip reconfigured
  std::uint32_t inits = 0;             ///< successful (re-)initialisations
  std::uint32_t stuck = 0;             ///< reads flagged as stuck output
  std::uint32_t fifo_overflows = 0;    ///< FIFO reads that found the chip's overflow flag set
  std::uint32_t fifo_bad_count = 0;    ///< FIFO levels beyond the chip's depth (FIFO flushed)
  std::uint32_t fifo_discarded = 0;    ///< partial FIFO samples, or samples beyond a batch's room, thrown away
  std::uint32_t fifo_bad_tags = 0;     ///< LSM6DSOX FIFO words with a tag the driver did not enable
};

struct ImuReading {
  Vec3f gyr_rad_s;
  Vec3f acc_m_s2;
  std::int16_t raw[6] = {};  ///< gx gy gz ax ay az, chip counts (for diagnostics)
  bool gyro_saturated = false;  ///< a gyro axis at a full-scale count (+32767 or −32768)
  bool acc_saturated = false;   ///< an accelerometer axis at a full-scale count
};

/// One sample out of a chip FIFO: the reading, and the chip's own time of it when the chip
/// time-stamps its FIFO (LSM6DSOX: TIMESTAMP words, 25 µs ticks, unwrapped), else 0.
struct FifoSample {
  ImuReading r;
  std::int64_t chip_time_us = 0;
  bool stuck = false;  ///< the stuck detector fired on this sample
};

/// What one ImuDriver::read_fifo() call returns, oldest sample first. Fixed capacity: one call
/// reads at most kMax samples (in bursts bounded by each driver); `more` says the chip holds more.
struct FifoBatch {
  static constexpr std::size_t kMax = 16;
  FifoSample s[kMax];
  std::size_t n = 0;
  bool has_chip_time = false;  ///< s[i].chip_time_us is the chip's time stamp
  bool overflow = false;       ///< the chip's overflow flag: samples were lost before these
  bool more = false;           ///< the FIFO still holds samples after these
  bool first_after_init = false;  ///< the first batch since init(): no continuity with earlier ones
  std::uint32_t discarded = 0;    ///< partial samples (cut by an overflow) or samples beyond kMax thrown away
  std::uint32_t pending = 0;      ///< whole samples the chip held at this call's level read

  /// Empties the batch at the start of a read_fifo() call.
  void begin(bool chip_time, bool first) {
    n = 0;
    has_chip_time = chip_time;
    overflow = false;
    more = false;
    first_after_init = first;
    discarded = 0;
    pending = 0;
  }
};

struct MagReading {
  Vec3f field_uT;
  bool fresh = false;      ///< a new conversion since the last read (else: the last value)
  bool overrun = false;    ///< a conversion was overwritten before it was read
  bool overflow = false;   ///< magnetic overflow (AK09916 HOFL) / an axis at a full-scale count
  std::int16_t raw[3] = {};
};

/// Accelerometer + gyroscope.
class ImuDriver {
 public:
  virtual ~ImuDriver() = default;
  [[nodiscard]] virtual const char* name() const = 0;
  /// Identity register check only. WrongId when another part answers.
  virtual hal::Status probe() = 0;
  /// Probe, soft reset, configuration (rate, ranges, data-ready routing), read-back check.
  virtual hal::Status init() = 0;
  /// One burst read of the output registers. NotReady: no new sample (nothing converted).
  /// StuckData: the sample is converted but the outputs have not changed for too long.
  virtual hal::Status read(ImuReading& out) = 0;
  /// The chip's self-test; leaves the chip re-initialised. SelfTestFailed on a bad shift.
  virtual hal::Status self_test() = 0;
  /// Reads the configuration registers back: ConfigMismatch when they differ from init().
  virtual hal::Status check_config() = 0;
  [[nodiscard]] virtual float gyro_range_rad_s() const = 0;
  [[nodiscard]] virtual float acc_range_m_s2() const = 0;
  [[nodiscard]] virtual const DriverCounters& counters() const = 0;
  /// FIFO batching, chosen before init() (init configures it): Unsupported when the part or
  /// driver has none. Off by default; read() is the sample path while it is off.
  virtual hal::Status set_fifo(bool on) { return on ? hal::Status::Unsupported : hal::Status::Ok; }
  [[nodiscard]] virtual bool fifo() const { return false; }
  /// FIFO on: the samples batched since the last call, oldest first, at most FifoBatch::kMax.
  /// NotReady: the FIFO is empty. A bus error in a later burst returns that error with the
  /// samples decoded before it in out (the rest stay in the chip). Corrupt: the level the chip
  /// reported cannot be (beyond its depth): the FIFO was flushed, out.overflow set.
  virtual hal::Status read_fifo(FifoBatch& out) {
    out.n = 0;
    return hal::Status::Unsupported;
  }
  /// Nominal sample period, µs (0 when unknown): the spacing assumed for FIFO samples that
  /// carry no chip time and whose neighbours do not bound them.
  [[nodiscard]] virtual float nominal_period_us() const { return 0.0f; }
};

/// Magnetometer.
class MagDriver {
 public:
  virtual ~MagDriver() = default;
  [[nodiscard]] virtual const char* name() const = 0;
  virtual hal::Status probe() = 0;
  virtual hal::Status init() = 0;
  /// Ok with fresh=false when no new conversion is there (the last value is kept in out).
  virtual hal::Status read(MagReading& out) = 0;
  virtual hal::Status self_test() = 0;
  virtual hal::Status check_config() = 0;
  [[nodiscard]] virtual float range_uT() const = 0;
  [[nodiscard]] virtual const DriverCounters& counters() const = 0;
};

constexpr float kPi = 3.14159265358979323846f;
constexpr float kStandardGravity = 9.80665f;  ///< m/s² per g
constexpr float kDegToRad = kPi / 180.0f;
constexpr float kUtPerGauss = 100.0f;

/// Bytes to 16-bit two's complement, explicitly (no type punning).
[[nodiscard]] constexpr std::int16_t le16(const std::uint8_t* p) {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>(p[0] | (p[1] << 8)));
}
[[nodiscard]] constexpr std::int16_t be16(const std::uint8_t* p) {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>((p[0] << 8) | p[1]));
}

/// True when one of the n counts from raw is a 16-bit ADC's end point (+32767 or −32768):
/// the chip clipped, the true value lies beyond. Decided on counts, never on scaled floats.
[[nodiscard]] constexpr bool at_full_scale(const std::int16_t* raw, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (raw[i] == 32767 || raw[i] == -32768) return true;
  return false;
}

/// The last step of every IMU read, one sample or FIFO: r.raw (gx gy gz ax ay az, counts)
/// scaled to SI (gyro_scale rad/s and acc_scale m/s² per LSB) and the saturation flags set
/// from the counts.
inline void scale_imu(ImuReading& r, float gyro_scale, float acc_scale) {
  r.gyr_rad_s = {gyro_scale * r.raw[0], gyro_scale * r.raw[1], gyro_scale * r.raw[2]};
  r.acc_m_s2 = {acc_scale * r.raw[3], acc_scale * r.raw[4], acc_scale * r.raw[5]};
  r.gyro_saturated = at_full_scale(r.raw, 3);
  r.acc_saturated = at_full_scale(r.raw + 3, 3);
}

/// Consecutive identical raw frames; a live MEMS sensor's noise never repeats for long.
template <std::size_t N>
class StuckDetector {
 public:
  /// Returns true when this frame makes `limit` identical frames in a row.
  bool update(const std::int16_t (&raw)[N], std::uint32_t limit) {
    bool same = have_;
    for (std::size_t i = 0; i < N; ++i) same = same && raw[i] == last_[i];
    for (std::size_t i = 0; i < N; ++i) last_[i] = raw[i];
    have_ = true;
    repeats_ = same ? repeats_ + 1 : 0;
    return repeats_ + 1 >= limit;
  }
  void reset() { have_ = false; repeats_ = 0; }

 private:
  std::int16_t last_[N] = {};
  std::uint32_t repeats_ = 0;
  bool have_ = false;
};

/// Appends one decoded FIFO sample (raw counts gx gy gz ax ay az) to the batch: scaled,
/// saturation flagged, the chip time set, and the stuck detector run (a stuck sample counted in
/// `counters`). read_fifo's burst sizing keeps b.n below FifoBatch::kMax; a sample that would
/// not fit all the same is refused: counted in b.discarded and counters.fifo_discarded, and
/// false returned.
inline bool push_fifo_sample(FifoBatch& b, const std::int16_t (&raw)[6], float gyro_scale, float acc_scale,
                             std::int64_t chip_time_us, StuckDetector<6>& stuck, std::uint32_t stuck_limit,
                             DriverCounters& counters) {
  if (b.n >= FifoBatch::kMax) {
    ++b.discarded;
    ++counters.fifo_discarded;
    return false;
  }
  FifoSample& fs = b.s[b.n++];
  for (std::size_t i = 0; i < 6; ++i) fs.r.raw[i] = raw[i];
  scale_imu(fs.r, gyro_scale, acc_scale);
  fs.chip_time_us = chip_time_us;
  fs.stuck = stuck.update(fs.r.raw, stuck_limit);
  if (fs.stuck) ++counters.stuck;
  return true;
}

}  // namespace drivers
