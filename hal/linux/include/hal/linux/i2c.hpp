// Linux backend of hal/i2c.hpp: hal::I2c over i2c-dev: I2C_RDWR, or SMBus transactions where the adapter is SMBus-only.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/i2c.hpp"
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

}  // namespace hal::lnx
