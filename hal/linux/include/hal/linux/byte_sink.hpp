// Linux backend of hal/byte_sink.hpp: hal::ByteSink on a termios serial port or any writable file (pty, pipe, file).
#pragma once

#include "hal/byte_sink.hpp"
#include "hal/linux/sys.hpp"

namespace hal::lnx {

/// A tty (set raw, 8N1, at the given baud) or any other writable file (pty, pipe, file).
class SerialSink final : public ByteSink {
 public:
  explicit SerialSink(Sys& sys) : sys_(sys) {}
  ~SerialSink() override;
  SerialSink(const SerialSink&) = delete;
  SerialSink& operator=(const SerialSink&) = delete;
  Status open(const char* path, unsigned baud = 115200, int write_timeout_ms = 50);
  Status write(ConstBytes data) override;
  [[nodiscard]] bool is_tty() const { return tty_; }

 private:
  Sys& sys_;
  int fd_ = -1;
  bool tty_ = false;
  int timeout_ms_ = 50;
};

}  // namespace hal::lnx
