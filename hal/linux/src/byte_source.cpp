// SerialSource: see byte_source.hpp.
#include "hal/linux/byte_source.hpp"

#include <fcntl.h>
#include <poll.h>

#include <cerrno>

namespace hal::lnx {

SerialSource::~SerialSource() {
  if (fd_ >= 0 && owned_) (void)sys_.close(fd_);
}

Status SerialSource::open(const char* path) {
  fd_ = sys_.open(path, O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) return Status::NotFound;
  owned_ = true;
  return Status::Ok;
}

Status SerialSource::read(Bytes out, std::size_t& n) {
  n = 0;
  if (fd_ < 0) return Status::InvalidArg;
  if (eof_ || out.empty()) return Status::Ok;
  // Poll first: the fd may be in blocking mode (a socket someone else opened), and a read
  // here must never wait.
  pollfd p{fd_, POLLIN, 0};
  const int ready = sys_.poll(&p, 1, 0);
  if (ready == 0) return Status::Ok;
  if (ready < 0) return sys_.last_errno() == EINTR ? Status::Ok : Status::IoError;
  for (;;) {
    const ssize_t r = sys_.read(fd_, out.data(), out.size());
    if (r > 0) {
      n = static_cast<std::size_t>(r);
      return Status::Ok;
    }
    if (r == 0) {
      eof_ = true;  // the other end went away: nothing more will come
      return Status::Ok;
    }
    const int err = sys_.last_errno();
    if (err == EINTR) continue;
    if (err == EAGAIN || err == EWOULDBLOCK) return Status::Ok;  // (a spurious wake-up)
    if (err == EIO) {
      eof_ = true;  // a pty whose other side closed
      return Status::Ok;
    }
    return Status::IoError;
  }
}

}  // namespace hal::lnx
