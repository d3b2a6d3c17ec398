// Linux backend of hal/i2c.hpp (see hal/linux/i2c.hpp).
// All kernel access goes through Sys.
#include "hal/linux/i2c.hpp"

#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>

#include <cerrno>
#include <cstring>

namespace hal::lnx {

Status i2c_status_from_errno(int err) {
  switch (err) {
    case ENXIO:
    case EREMOTEIO: return Status::Nack;
    case ETIMEDOUT: return Status::Timeout;
    case EAGAIN: return Status::BusError;  // arbitration lost
    case EINVAL:
    case EOPNOTSUPP: return Status::Unsupported;
    default: return Status::IoError;
  }
}

LinuxI2c::~LinuxI2c() {
  if (fd_ >= 0) (void)sys_.close(fd_);
}

Status LinuxI2c::open(const char* device) {
  if (fd_ >= 0) (void)sys_.close(fd_);
  mode_ = Mode::Closed;
  slave_ = -1;
  fd_ = sys_.open(device, O_RDWR | O_CLOEXEC);
  if (fd_ < 0) return sys_.last_errno() == ENOENT ? Status::NotFound : Status::IoError;
  funcs_ = 0;
  if (sys_.ioctl(fd_, I2C_FUNCS, &funcs_) < 0) return Status::IoError;
  if (funcs_ & I2C_FUNC_I2C) {
    mode_ = Mode::Rdwr;
  } else if ((funcs_ & I2C_FUNC_SMBUS_READ_BYTE_DATA) && (funcs_ & I2C_FUNC_SMBUS_WRITE_BYTE_DATA)) {
    mode_ = Mode::Smbus;
  } else {
    return Status::Unsupported;
  }
  return Status::Ok;
}

Status LinuxI2c::transfer(std::uint8_t addr, ConstBytes tx, Bytes rx) {
  if (addr > 0x7F || (tx.empty() && rx.empty())) return Status::InvalidArg;
  switch (mode_) {
    case Mode::Rdwr: return transfer_rdwr(addr, tx, rx);
    case Mode::Smbus: return transfer_smbus(addr, tx, rx);
    case Mode::Closed: break;
  }
  return Status::IoError;
}

Status LinuxI2c::transfer_rdwr(std::uint8_t addr, ConstBytes tx, Bytes rx) {
  if (tx.size() > 0xFFFF || rx.size() > 0xFFFF) return Status::InvalidArg;
  i2c_msg msgs[2] = {};
  std::uint32_t n = 0;
  if (!tx.empty()) {
    msgs[n].addr = addr;
    msgs[n].flags = 0;
    msgs[n].len = static_cast<__u16>(tx.size());
    msgs[n].buf = const_cast<__u8*>(tx.data());  // the kernel only reads a write message
    ++n;
  }
  if (!rx.empty()) {
    msgs[n].addr = addr;
    msgs[n].flags = I2C_M_RD;
    msgs[n].len = static_cast<__u16>(rx.size());
    msgs[n].buf = rx.data();
    ++n;
  }
  i2c_rdwr_ioctl_data data{msgs, n};
  if (sys_.ioctl(fd_, I2C_RDWR, &data) < 0) return i2c_status_from_errno(sys_.last_errno());
  return Status::Ok;
}

Status LinuxI2c::transfer_smbus(std::uint8_t addr, ConstBytes tx, Bytes rx) {
  // SMBus can express "command + data" only: register reads and writes, as the drivers use.
  if (tx.empty()) return Status::Unsupported;
  i2c_smbus_data data{};
  i2c_smbus_ioctl_data req{};
  req.command = tx[0];
  req.data = &data;
  if (!rx.empty()) {
    if (tx.size() != 1 || rx.size() > kSmbusBlockMax) return Status::Unsupported;
    req.read_write = I2C_SMBUS_READ;
    if (rx.size() == 1) {
      req.size = I2C_SMBUS_BYTE_DATA;
    } else {
      if (!(funcs_ & I2C_FUNC_SMBUS_READ_I2C_BLOCK)) return Status::Unsupported;
      req.size = I2C_SMBUS_I2C_BLOCK_DATA;
      data.block[0] = static_cast<__u8>(rx.size());
    }
  } else {
    req.read_write = I2C_SMBUS_WRITE;
    if (tx.size() == 1) {
      req.size = I2C_SMBUS_BYTE;  // the command byte alone
    } else if (tx.size() == 2) {
      req.size = I2C_SMBUS_BYTE_DATA;
      data.byte = tx[1];
    } else {
      if (tx.size() - 1 > kSmbusBlockMax || !(funcs_ & I2C_FUNC_SMBUS_WRITE_I2C_BLOCK)) return Status::Unsupported;
      req.size = I2C_SMBUS_I2C_BLOCK_DATA;
      data.block[0] = static_cast<__u8>(tx.size() - 1);
      for (std::size_t i = 1; i < tx.size(); ++i) data.block[i] = tx[i];
    }
  }
  if (slave_ != addr) {
    if (sys_.ioctl(fd_, I2C_SLAVE, reinterpret_cast<void*>(static_cast<unsigned long>(addr))) < 0)
      return sys_.last_errno() == EBUSY ? Status::BusError : i2c_status_from_errno(sys_.last_errno());
    slave_ = addr;
  }
  if (sys_.ioctl(fd_, I2C_SMBUS, &req) < 0) return i2c_status_from_errno(sys_.last_errno());
  if (!rx.empty()) {
    if (rx.size() == 1) {
      rx[0] = data.byte;
    } else {
      if (data.block[0] < rx.size()) return Status::IoError;  // short block
      for (std::size_t i = 0; i < rx.size(); ++i) rx[i] = data.block[i + 1];
    }
  }
  return Status::Ok;
}

}  // namespace hal::lnx
