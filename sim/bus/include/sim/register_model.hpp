// Base of the register-level chip models: a register file behind the I2C protocol the ST and
// TDK parts share (first written byte = register address, then data; reads continue from
// the address with the chip's own auto-increment rule), plus the fault hooks.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "sim/bus.hpp"
#include "sim/clock.hpp"
#include "sim/fault.hpp"

namespace sim {

class RegisterModel : public I2cDevice {
 public:
  hal::Status on_transfer(hal::ConstBytes tx, hal::Bytes rx) override;
  /// Byte-level reads (I2cDevice::read_begin): a register fault is matched against the first
  /// register only, as the length is not known yet.
  hal::Status read_begin(hal::ConstBytes tx) override;
  std::uint8_t read_next() override;
  void read_end() override;

  [[nodiscard]] FaultSet& faults() { return faults_; }
  [[nodiscard]] const FaultSet& faults() const { return faults_; }
  /// Register value as stored (no read side effects), for tests.
  [[nodiscard]] virtual std::uint8_t peek(std::uint16_t reg) const { return regs_[reg & 0xFFu]; }
  /// Power-on reset (registers to their defaults), as on a spontaneous chip reset.
  virtual void power_on_reset() = 0;
  [[nodiscard]] std::uint32_t resets() const { return resets_; }
  [[nodiscard]] std::uint32_t writes() const { return writes_; }

 protected:
  explicit RegisterModel(VirtualClock& clock) : clock_(clock) {}

  /// Sub-address byte → first register (e.g. strip an auto-increment flag).
  [[nodiscard]] virtual std::uint16_t decode_address(std::uint8_t sub) const { return sub; }
  /// Next register of a burst from reg; `sub` is the original sub-address byte.
  [[nodiscard]] virtual std::uint16_t next_address(std::uint16_t reg, std::uint8_t sub) const {
    (void)sub;
    return static_cast<std::uint16_t>((reg + 1u) & 0xFFu);
  }
  virtual std::uint8_t read_register(std::uint16_t reg) { return regs_[reg & 0xFFu]; }
  virtual void write_register(std::uint16_t reg, std::uint8_t v) { regs_[reg & 0xFFu] = v; }
  /// Called after each transfer with the registers it read (for flags cleared on read).
  virtual void after_read(std::uint16_t first, std::size_t n, std::uint8_t sub) { (void)first; (void)n; (void)sub; }
  /// Whether reg (as decoded) is the identity register (for wrongid).
  [[nodiscard]] virtual bool is_identity(std::uint16_t reg) const = 0;
  /// Time-based faults (reset) are applied here; models call it before every event too.
  void apply_time_faults();
  [[nodiscard]] bool fault_active(FaultKind k);
  /// Register address of an identity fault value, if one is active.
  [[nodiscard]] bool wrong_id(std::uint8_t& value);

  VirtualClock& clock_;
  std::array<std::uint8_t, 256> regs_{};
  FaultSet faults_;
  std::uint32_t resets_ = 0;
  std::uint32_t writes_ = 0;

 private:
  /// A read under way: the next register, where it began, how many bytes so far.
  struct ReadCursor {
    std::uint16_t r = 0;
    std::uint16_t first = 0;
    std::uint8_t sub = 0;
    bool id_fault = false;
    std::uint8_t bad_id = 0;
    std::size_t n = 0;
    bool open = false;
  };
  /// Faults, then the written bytes; the cursor left at the first register to read.
  hal::Status begin(hal::ConstBytes tx, std::size_t rx_len, ReadCursor& c);
  std::uint8_t next(ReadCursor& c);
  ReadCursor cursor_{};
};

}  // namespace sim
