// Linux backend of hal/byte_sink.hpp: hal::ByteSink on a termios serial port, a pty or a pipe
// (a regular file only when asked for).
#pragma once

#include <cstdint>

#include "hal/byte_sink.hpp"
#include "hal/linux/sys.hpp"

namespace hal::lnx {

/// A tty (set raw, 8N1, at the given baud), or another character device (pty, /dev/null) or a
/// pipe; a regular file only when asked for (Target::File). Device is the default so that a
/// mistyped /dev path is refused (NotFound when absent, InvalidArg when it names a regular
/// file or a directory) instead of silently creating a file and "streaming" into it.
class SerialSink final : public ByteSink {
 public:
  enum class Target : std::uint8_t {
    Device,  ///< an existing character device or pipe; never created
    File,    ///< append to a file, created when absent (rw-r--r--)
  };
  explicit SerialSink(Sys& sys) : sys_(sys) {}
  ~SerialSink() override;
  SerialSink(const SerialSink&) = delete;
  SerialSink& operator=(const SerialSink&) = delete;
  Status open(const char* path, unsigned baud = 115200, int write_timeout_ms = 50,
              Target target = Target::Device);
  Status write(ConstBytes data) override;
  [[nodiscard]] bool is_tty() const { return tty_; }
  /// The last open() was refused because the path is a regular file or directory (Device).
  [[nodiscard]] bool not_a_device() const { return not_device_; }

 private:
  Sys& sys_;
  int fd_ = -1;
  bool tty_ = false;
  bool not_device_ = false;
  int timeout_ms_ = 50;
};

}  // namespace hal::lnx
