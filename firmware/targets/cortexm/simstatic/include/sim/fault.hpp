// TARGET-SIDE STAND-IN for sim/bus/include/sim/fault.hpp (the QEMU images only): the same
// Fault record and FaultSet with a fixed capacity instead of a std::vector; no text parser
// (the QEMU main has its own, on C strings: firmware/targets/cortexm/qemu/fault_arg.cpp).
#pragma once

#include <cstddef>
#include <cstdint>

#include "sim/clock.hpp"

namespace sim {

enum class FaultKind : std::uint8_t { Nack, Timeout, BusError, Stuck, WrongId, Reset, NoDrdy, Overrun };

struct Fault {
  FaultKind kind = FaultKind::Nack;
  int reg = -1;
  std::int64_t from_us = 0;
  std::int64_t to_us = kNever;
  std::uint32_t count = 0;
  std::uint8_t value = 0x00;
  std::uint32_t hits = 0;
  bool fired = false;
  [[nodiscard]] bool active(std::int64_t t) const {
    return t >= from_us && t < to_us && (count == 0 || hits < count);
  }
};

[[nodiscard]] const char* to_string(FaultKind k);

class FaultSet {
 public:
  static constexpr std::size_t kCapacity = 4;
  /// False when full (the fault is not installed).
  bool add(const Fault& f) {
    if (n_ >= kCapacity) return false;
    faults_[n_++] = f;
    return true;
  }
  void clear() { n_ = 0; }

  /// What register_model.cpp iterates: a view with begin()/end().
  class View {
   public:
    View(Fault* b, Fault* e) : b_(b), e_(e) {}
    [[nodiscard]] Fault* begin() const { return b_; }
    [[nodiscard]] Fault* end() const { return e_; }
    [[nodiscard]] std::size_t size() const { return static_cast<std::size_t>(e_ - b_); }
   private:
    Fault* b_;
    Fault* e_;
  };
  class ConstView {
   public:
    ConstView(const Fault* b, const Fault* e) : b_(b), e_(e) {}
    [[nodiscard]] const Fault* begin() const { return b_; }
    [[nodiscard]] const Fault* end() const { return e_; }
   private:
    const Fault* b_;
    const Fault* e_;
  };
  [[nodiscard]] View all() { return View(faults_, faults_ + n_); }
  [[nodiscard]] ConstView all() const { return ConstView(faults_, faults_ + n_); }
  [[nodiscard]] std::uint32_t total_hits() const {
    std::uint32_t n = 0;
    for (std::size_t i = 0; i < n_; ++i) n += faults_[i].hits;
    return n;
  }

 private:
  Fault faults_[kCapacity];
  std::size_t n_ = 0;
};

}  // namespace sim
