// Driver for the AKM AK09916 magnetometer inside the ICM-20948, reached directly at 0x0C once
// the ICM-20948 driver has enabled I2C bypass: identity (WIA1/WIA2), soft reset, continuous
// 100 Hz mode, one-burst ST1..ST2 read (reading ST2 ends the read-out, as the chip requires),
// conversion to µT in the ICM-20948 accelerometer/gyro frame (the die's y and z axes point
// the other way), the datasheet self-test, and a read-back check of CNTL2.
#pragma once

#include <cstdint>

#include "drivers/ak09916_registers.hpp"
#include "drivers/sensor.hpp"
#include "hal/clock.hpp"
#include "hal/i2c.hpp"

namespace drivers {

struct Ak09916Config {
  ak09916::Mode mode = ak09916::Mode::Cont100Hz;
  /// (x, y, z)_die → (x, −y, −z) = ICM-20948 accel/gyro axes. The ICM-20948 data sheet
  /// (DS-000189, "Orientation of axes of sensitivity") gives this as a figure only; the mapping
  /// agrees with several independent public ICM-20948 drivers (checked 2026-12-12). Verify the
  /// sign of yaw on a real board before relying on it.
  bool to_package_frame = true;
  std::uint32_t stuck_limit = 400;
};

class Ak09916 final : public MagDriver {
 public:
  Ak09916(hal::I2c& bus, hal::Clock& clock, std::uint8_t addr = ak09916::kAddr,
          const Ak09916Config& config = {});
  void configure(const Ak09916Config& config) { config_ = config; }

  [[nodiscard]] const char* name() const override { return "ak09916"; }
  hal::Status probe() override;
  hal::Status init() override;
  hal::Status read(MagReading& out) override;
  hal::Status self_test() override;
  hal::Status check_config() override;
  [[nodiscard]] float range_uT() const override {
    return static_cast<float>(ak09916::kMaxCount) * ak09916::kUtPerLsb;
  }
  [[nodiscard]] const DriverCounters& counters() const override { return counters_; }
  [[nodiscard]] const std::int16_t* last_self_test_raw() const { return st_raw_; }

 private:
  hal::Status rd(std::uint8_t reg, hal::Bytes out);
  hal::Status wr(std::uint8_t reg, std::uint8_t value);

  hal::I2c& bus_;
  hal::Clock& clock_;
  std::uint8_t addr_;
  Ak09916Config config_;
  DriverCounters counters_{};
  StuckDetector<3> stuck_{};
  MagReading last_{};
  std::int16_t st_raw_[3] = {};
};

}  // namespace drivers
