// Linux backend of hal/data_ready.hpp (see hal/linux/data_ready.hpp).
// All kernel and libgpiod access goes through Sys.
#include "hal/linux/data_ready.hpp"

#include <cerrno>

namespace hal::lnx {

GpiodDataReady::~GpiodDataReady() {
  if (line_ != nullptr) sys_.line_release(line_);
  if (chip_ != nullptr) sys_.chip_close(chip_);
}

Status GpiodDataReady::open(const char* chip, unsigned int line, const char* consumer) {
  chip_ = sys_.chip_open_by_name(chip);
  if (chip_ == nullptr) return Status::NotFound;
  line_ = sys_.chip_get_line(chip_, line);
  if (line_ == nullptr) return Status::NotFound;
  if (sys_.line_request_rising_edge_events(line_, consumer) < 0) {
    line_ = nullptr;  // not requested: nothing to release
    return sys_.last_errno() == EBUSY ? Status::BusError : Status::IoError;
  }
  return Status::Ok;
}

Status GpiodDataReady::wait(std::uint32_t timeout_us, std::int64_t& edge_t_us, std::uint32_t& missed) {
  missed = 0;
  if (line_ == nullptr) return Status::InvalidArg;
  timespec ts{static_cast<time_t>(timeout_us / 1000000u), static_cast<long>(timeout_us % 1000000u) * 1000};
  int r = sys_.line_event_wait(line_, &ts);
  if (r < 0) return Status::IoError;
  if (r == 0) return Status::Timeout;
  gpiod_line_event ev{};
  std::uint32_t got = 0;
  // Drain: events already queued are older edges whose data the registers no longer hold.
  do {
    if (sys_.line_event_read(line_, &ev) < 0) return got > 0 ? Status::Ok : Status::IoError;
    if (ev.event_type == GPIOD_LINE_EVENT_RISING_EDGE) ++got;
    timespec zero{0, 0};
    r = sys_.line_event_wait(line_, &zero);
  } while (r > 0 && got < 64);
  if (got == 0) return Status::Timeout;  // only falling edges (should not happen)
  missed = got - 1;
  const std::int64_t stamp = static_cast<std::int64_t>(ev.ts.tv_sec) * 1000000 + ev.ts.tv_nsec / 1000;
  const std::int64_t now = clock_.now_us();
  // Kernels before 5.7 stamp events with CLOCK_REALTIME: then use the read time instead.
  edge_t_us = (stamp <= now && now - stamp < 1000000) ? stamp : now;
  return Status::Ok;
}

}  // namespace hal::lnx
