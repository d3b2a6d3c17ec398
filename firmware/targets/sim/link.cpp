// node-sim's output links: see link.hpp.
#include "link.hpp"

#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <thread>

namespace sim {

bool split_host_port(const std::string& s, std::string& host, std::string& port) {
  const auto c = s.rfind(':');
  if (c == std::string::npos || c + 1 >= s.size()) return false;
  host = s.substr(0, c);
  port = s.substr(c + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (host.empty()) host = "127.0.0.1";
  return port.find_first_not_of("0123456789") == std::string::npos;
}

TcpSink::~TcpSink() {
  if (fd_ >= 0) ::close(fd_);
}

bool TcpSink::connect(const std::string& host, const std::string& port, int connect_timeout_ms,
                      int write_timeout_ms, std::string& err) {
  timeout_ms_ = write_timeout_ms;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(connect_timeout_ms);
  for (;;) {
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* res = nullptr;
    const int g = ::getaddrinfo(host.c_str(), port.c_str(), &hints, &res);
    if (g != 0) {
      err = host + ":" + port + ": " + ::gai_strerror(g);
      return false;
    }
    int last = 0;
    for (addrinfo* a = res; a != nullptr; a = a->ai_next) {
      const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
      if (fd < 0) continue;
      if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0) {
        fd_ = fd;
        break;
      }
      last = errno;
      ::close(fd);
    }
    ::freeaddrinfo(res);
    if (fd_ >= 0) return true;
    if (std::chrono::steady_clock::now() >= deadline) {
      err = host + ":" + port + ": " + std::strerror(last);
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

hal::Status TcpSink::write(hal::ConstBytes data) {
  if (fd_ < 0) return hal::Status::InvalidArg;
  std::size_t done = 0;
  while (done < data.size()) {
    // MSG_NOSIGNAL: a receiver that went away is an error status, not SIGPIPE.
    const ssize_t n = ::send(fd_, data.data() + done, data.size() - done, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return hal::Status::IoError;
    pollfd p{fd_, POLLOUT, 0};
    const int r = ::poll(&p, 1, timeout_ms_);
    if (r == 0) return hal::Status::Timeout;
    if (r < 0 && errno != EINTR) return hal::Status::IoError;
  }
  return hal::Status::Ok;
}

std::int64_t LinkSink::wall_ns_at(std::int64_t v_us) const {
  const double wall_us = static_cast<double>(v_us - v0_us_) / (speed_ * (1.0 + ppm_ * 1e-6));
  return std::chrono::duration_cast<std::chrono::nanoseconds>(w0_.time_since_epoch()).count() +
         static_cast<std::int64_t>(std::llround(wall_us * 1e3));
}

void LinkSink::pace() {
  if (speed_ > 0.0) {
    const std::int64_t v = clock_.now_us();
    const auto w = std::chrono::steady_clock::now();
    if (!started_) {
      started_ = true;
      v0_us_ = v;
      w0_ = w;
    } else {
      const auto due = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(wall_ns_at(v)));
      if (due > w) std::this_thread::sleep_until(due);
    }
  }
}

hal::Status LinkSink::write(hal::ConstBytes data) {
  if (dead_) return last_error_;
  pace();
  if (speed_ > 0.0 && jitter_mean_us_ > 0.0) {
    // Exponential latency by inversion, u in [0, 1) from the top 53 bits: the same numbers
    // for a seed on every platform.
    const double u = static_cast<double>(rng_() >> 11) * (1.0 / 9007199254740992.0);
    const double lat_us = -jitter_mean_us_ * std::log1p(-u);
    last_drawn_us_ = lat_us;
    auto due = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(wall_ns_at(clock_.now_us()))) +
               std::chrono::nanoseconds(static_cast<std::int64_t>(lat_us * 1e3));
    if (due < send_due_) due = send_due_;  // a FIFO link: never ahead of the frame before
    send_due_ = due;
    if (due > std::chrono::steady_clock::now()) std::this_thread::sleep_until(due);
  }
  const hal::Status s = inner_.write(data);
  last_sent_ns_ = std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::steady_clock::now().time_since_epoch()).count();
  if (s == hal::Status::Ok) {
    failures_in_row_ = 0;
    bytes_ += data.size();
    return s;
  }
  last_error_ = s;
  ++failures_total_;
  if (++failures_in_row_ >= max_failures_) dead_ = true;
  return s;
}

}  // namespace sim
