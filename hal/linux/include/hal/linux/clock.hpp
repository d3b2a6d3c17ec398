// Linux backend of hal/clock.hpp: hal::Clock on CLOCK_MONOTONIC.
#pragma once

#include <cstdint>

#include "hal/clock.hpp"

namespace hal::lnx {

class LinuxClock final : public Clock {
 public:
  [[nodiscard]] std::int64_t now_us() override;
  void sleep_us(std::uint32_t us) override;
};

}  // namespace hal::lnx
