// The virtual I2C bus: devices attached at 7-bit addresses, implementing hal::I2c so the
// drivers run unchanged. An address with no (present) device NACKs, as on a real bus.
// One header for both worlds: the host simulation (transfer() in sim/bus/src/bus.cpp) and the
// QEMU images, where the chip models run on the MCU (transfer() in
// firmware/targets/cortexm/simstatic/src/sim_static.cpp, which also counts the models' time).
// A fixed table of the 128 addresses: no heap on either side.
#pragma once

#include <cstdint>

#include "hal/i2c.hpp"

namespace sim {

class I2cDevice {
 public:
  virtual ~I2cDevice() = default;
  virtual hal::Status on_transfer(hal::ConstBytes tx, hal::Bytes rx) = 0;
  /// False while the device is not reachable (e.g. behind a disabled bypass switch).
  [[nodiscard]] virtual bool present() const { return true; }
  /// The read half of on_transfer one byte at a time, for a controller model that clocks the
  /// bytes in and learns how many there are only when the master NACKs the last one:
  /// read_begin(tx) with the bytes written before the repeated START, read_next() per byte
  /// clocked, read_end(n). The same effects as on_transfer(tx, rx) with n bytes. A device
  /// without it answers Unsupported.
  virtual hal::Status read_begin(hal::ConstBytes tx) {
    (void)tx;
    return hal::Status::Unsupported;
  }
  virtual std::uint8_t read_next() { return 0xFF; }
  virtual void read_end() {}
};

class VirtualBus final : public hal::I2c {
 public:
  /// Addresses above 0x7F are not 7-bit addresses: ignored (transfer() refuses them).
  void attach(std::uint8_t addr, I2cDevice& dev) {
    if (addr < 128) devices_[addr] = &dev;
  }
  void detach(std::uint8_t addr) {
    if (addr < 128) devices_[addr] = nullptr;
  }
  hal::Status transfer(std::uint8_t addr, hal::ConstBytes tx, hal::Bytes rx) override;
  /// The device at addr (nullptr: none attached): for a model of a bus controller that moves
  /// one byte at a time and asks the device itself (sim/f411's I2C1).
  [[nodiscard]] I2cDevice* device(std::uint8_t addr) const { return addr < 128 ? devices_[addr] : nullptr; }

  struct Counters {
    std::uint64_t transfers = 0;
    std::uint64_t failed = 0;
    std::uint64_t bytes = 0;
  };
  [[nodiscard]] const Counters& counters() const { return counters_; }

 private:
  I2cDevice* devices_[128] = {};
  Counters counters_{};
};

}  // namespace sim
