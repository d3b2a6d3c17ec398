// Linux backend of hal/clock.hpp (see hal/linux/clock.hpp).
#include "hal/linux/clock.hpp"

#include <time.h>

#include <cerrno>

namespace hal::lnx {

std::int64_t LinuxClock::now_us() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

void LinuxClock::sleep_us(std::uint32_t us) {
  timespec ts{static_cast<time_t>(us / 1000000u), static_cast<long>(us % 1000000u) * 1000};
  while (::nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

}  // namespace hal::lnx
