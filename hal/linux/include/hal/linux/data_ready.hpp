// Linux backend of hal/data_ready.hpp: hal::DataReady from libgpiod v1.6 rising-edge events.
#pragma once

#include <cstdint>

#include "hal/clock.hpp"
#include "hal/data_ready.hpp"
#include "hal/linux/sys.hpp"

namespace hal::lnx {

class GpiodDataReady final : public DataReady {
 public:
  GpiodDataReady(Sys& sys, Clock& clock) : sys_(sys), clock_(clock) {}
  ~GpiodDataReady() override;
  GpiodDataReady(const GpiodDataReady&) = delete;
  GpiodDataReady& operator=(const GpiodDataReady&) = delete;

  /// gpiod_chip_open_by_name(chip) → line → rising-edge event request.
  Status open(const char* chip, unsigned int line, const char* consumer = "marg-node");
  /// Waits for an event; drains the queue so the returned edge is the latest (older ones
  /// are counted in missed). The edge time is the kernel's time stamp when it is on the
  /// monotonic clock (kernels ≥ 5.7), else the time the event was read.
  Status wait(std::uint32_t timeout_us, std::int64_t& edge_t_us, std::uint32_t& missed) override;

 private:
  Sys& sys_;
  Clock& clock_;
  gpiod_chip* chip_ = nullptr;
  gpiod_line* line_ = nullptr;
};

}  // namespace hal::lnx
