// Linux backend of hal/byte_sink.hpp (see hal/linux/byte_sink.hpp).
// All kernel access goes through Sys.
#include "hal/linux/byte_sink.hpp"

#include <fcntl.h>

#include <cerrno>

namespace hal::lnx {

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

Status SerialSink::open(const char* path, unsigned baud, int write_timeout_ms) {
  timeout_ms_ = write_timeout_ms;
  fd_ = sys_.open(path, O_WRONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC | O_CREAT | O_APPEND);
  if (fd_ < 0) return Status::NotFound;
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

}  // namespace hal::lnx
