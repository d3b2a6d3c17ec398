// Linux HAL backends: see backends.hpp. All kernel and libgpiod access goes through Sys.
#include "hal/linux/backends.hpp"

#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>

#include <cerrno>
#include <cstdio>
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

namespace {
speed_t baud_constant(unsigned baud) {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    default: return B0;
  }
}
}  // namespace

SerialSink::~SerialSink() {
  if (fd_ >= 0) (void)sys_.close(fd_);
}

Status SerialSink::open(const char* path, unsigned baud, int write_timeout_ms, Target target) {
  timeout_ms_ = write_timeout_ms;
  not_device_ = false;
  const int create = target == Target::File ? O_CREAT : 0;
  fd_ = sys_.open(path, O_WRONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC | O_APPEND | create);
  if (fd_ < 0) return Status::NotFound;
  struct stat st {};
  if (sys_.fstat(fd_, &st) != 0) return Status::IoError;
  const bool device = S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode) || S_ISSOCK(st.st_mode);
  if (!device && !(target == Target::File && S_ISREG(st.st_mode))) {
    (void)sys_.close(fd_);
    fd_ = -1;
    not_device_ = true;
    return Status::InvalidArg;  // a regular file (or directory) where a device was expected
  }
  termios t{};
  tty_ = sys_.tcgetattr(fd_, &t) == 0;
  if (!tty_) return Status::Ok;  // a file, pipe or pty master: no line settings
  const speed_t sp = baud_constant(baud);
  if (sp == B0) return Status::InvalidArg;
  cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
  cfsetispeed(&t, sp);
  cfsetospeed(&t, sp);
  if (sys_.tcsetattr(fd_, TCSANOW, &t) < 0) return Status::IoError;
  return Status::Ok;
}

Status SerialSink::write(ConstBytes data) {
  if (fd_ < 0) return Status::InvalidArg;
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = sys_.write(fd_, data.data() + done, data.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    const int err = sys_.last_errno();
    if (n < 0 && err == EINTR) continue;
    if (n < 0 && err != EAGAIN) return Status::IoError;
    pollfd p{fd_, POLLOUT, 0};  // full output buffer: wait, but not forever
    const int r = sys_.poll(&p, 1, timeout_ms_);
    if (r == 0) return Status::Timeout;
    if (r < 0 && sys_.last_errno() != EINTR) return Status::IoError;
  }
  return Status::Ok;
}

Status FileStorage::read(std::size_t offset, Bytes out) {
  if (offset > capacity_ || out.size() > capacity_ - offset) return Status::InvalidArg;
  for (auto& b : out) b = 0xFF;
  std::FILE* f = std::fopen(path_, "rb");
  if (f == nullptr) return Status::Ok;  // blank
  if (std::fseek(f, static_cast<long>(offset), SEEK_SET) == 0) (void)std::fread(out.data(), 1, out.size(), f);
  std::fclose(f);
  return Status::Ok;
}

Status FileStorage::write(std::size_t offset, ConstBytes data) {
  if (offset > capacity_ || data.size() > capacity_ - offset) return Status::InvalidArg;
  std::uint8_t img[1024];
  if (capacity_ > sizeof img) return Status::InvalidArg;
  if (read(0, Bytes(img, capacity_)) != Status::Ok) return Status::IoError;
  for (std::size_t i = 0; i < data.size(); ++i) img[offset + i] = data[i];
  std::FILE* f = std::fopen(path_, "wb");
  if (f == nullptr) return Status::IoError;
  const bool ok = std::fwrite(img, 1, capacity_, f) == capacity_;
  return (std::fclose(f) == 0 && ok) ? Status::Ok : Status::IoError;
}

}  // namespace hal::lnx
