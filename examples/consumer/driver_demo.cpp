// marg::drivers + marg::hal: a driver over your own hal::I2c. This bus has no chip on it, so
// the driver's start-up must report the missing chip (a NACK), not hang or pretend.
#include <cstdio>

#include "drivers/lsm6dsox.hpp"
#include "hal/clock.hpp"
#include "hal/i2c.hpp"

namespace {
class EmptyBus final : public hal::I2c {
 public:
  hal::Status transfer(std::uint8_t, hal::ConstBytes, hal::Bytes) override { return hal::Status::Nack; }
};
class StepClock final : public hal::Clock {
 public:
  std::int64_t now_us() override { return t_; }
  void sleep_us(std::uint32_t us) override { t_ += us; }

 private:
  std::int64_t t_ = 0;
};
}  // namespace

int main() {
  EmptyBus bus;
  StepClock clock;
  drivers::Lsm6dsox imu(bus, clock);
  const hal::Status s = imu.init();
  std::printf("init on an empty bus: %s\n", hal::to_string(s));
  return s == hal::Status::Nack ? 0 : 1;
}
