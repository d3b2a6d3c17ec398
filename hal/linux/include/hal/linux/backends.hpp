// Linux implementations of the HAL: i2c-dev (I2C_RDWR, or SMBus transactions where the
// adapter is SMBus-only), libgpiod v1.6 rising-edge events for data ready, CLOCK_MONOTONIC,
// a termios serial port (or any file/pty/pipe) as the byte sink, a file as storage.
#pragma once

#include <cstdint>

#include "hal/byte_sink.hpp"
#include "hal/clock.hpp"
#include "hal/data_ready.hpp"
#include "hal/i2c.hpp"
#include "hal/storage.hpp"
#include "hal/linux/sys.hpp"

namespace hal::lnx {

/// Maps an errno from an I2C ioctl to a Status (ENXIO/EREMOTEIO: NACK, ETIMEDOUT: timeout,
/// EAGAIN: arbitration lost, EINVAL/EOPNOTSUPP: request the adapter cannot do).
[[nodiscard]] Status i2c_status_from_errno(int err);

class LinuxI2c final : public I2c {
 public:
  enum class Mode : std::uint8_t { Closed, Rdwr, Smbus };
  explicit LinuxI2c(Sys& sys) : sys_(sys) {}
  ~LinuxI2c() override;
  LinuxI2c(const LinuxI2c&) = delete;
  LinuxI2c& operator=(const LinuxI2c&) = delete;

  /// Opens /dev/i2c-N and picks the mode from I2C_FUNCS: I2C_RDWR when the adapter has
  /// I2C_FUNC_I2C, else SMBus byte-data / I2C-block transactions, else Unsupported.
  Status open(const char* device);
  [[nodiscard]] Mode mode() const { return mode_; }
  Status transfer(std::uint8_t addr, ConstBytes tx, Bytes rx) override;

  static constexpr std::size_t kSmbusBlockMax = 32;

 private:
  Status transfer_rdwr(std::uint8_t addr, ConstBytes tx, Bytes rx);
  Status transfer_smbus(std::uint8_t addr, ConstBytes tx, Bytes rx);
  Sys& sys_;
  int fd_ = -1;
  Mode mode_ = Mode::Closed;
  unsigned long funcs_ = 0;
  int slave_ = -1;  ///< address last set with I2C_SLAVE (SMBus mode)
};

class LinuxClock final : public Clock {
 public:
  [[nodiscard]] std::int64_t now_us() override;
  void sleep_us(std::uint32_t us) override;
};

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

/// A small file as persistent storage (absent file: blank, reads 0xFF).
class FileStorage final : public Storage {
 public:
  FileStorage(const char* path, std::size_t capacity) : path_(path), capacity_(capacity) {}
  [[nodiscard]] std::size_t capacity() const override { return capacity_; }
  Status read(std::size_t offset, Bytes out) override;
  Status write(std::size_t offset, ConstBytes data) override;

 private:
  const char* path_;
  std::size_t capacity_;
};

}  // namespace hal::lnx
