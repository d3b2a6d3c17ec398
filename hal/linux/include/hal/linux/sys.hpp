// The seam between the Linux HAL and the kernel: every system call and libgpiod (v1.6) call
// the backends make goes through Sys, so tests can check the exact requests (i2c_msg,
// SMBus transactions, event handling) with a fake, on a machine with no I2C or GPIO.
#pragma once

#include <gpiod.h>
#include <poll.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <termios.h>
#include <time.h>

namespace hal::lnx {

class Sys {
 public:
  virtual ~Sys() = default;
  virtual int open(const char* path, int flags) = 0;
  virtual int close(int fd) = 0;
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual ssize_t read(int fd, void* buf, size_t n) = 0;
  virtual ssize_t write(int fd, const void* buf, size_t n) = 0;
  virtual int poll(struct pollfd* fds, nfds_t n, int timeout_ms) = 0;
  virtual int tcgetattr(int fd, struct termios* t) = 0;
  virtual int tcsetattr(int fd, int when, const struct termios* t) = 0;
  virtual int fstat(int fd, struct stat* st) = 0;
  /// errno of the last failed call.
  [[nodiscard]] virtual int last_errno() const = 0;

  virtual gpiod_chip* chip_open_by_name(const char* name) = 0;
  virtual void chip_close(gpiod_chip* chip) = 0;
  virtual gpiod_line* chip_get_line(gpiod_chip* chip, unsigned int offset) = 0;
  virtual int line_request_rising_edge_events(gpiod_line* line, const char* consumer) = 0;
  virtual int line_event_wait(gpiod_line* line, const struct timespec* timeout) = 0;
  virtual int line_event_read(gpiod_line* line, gpiod_line_event* event) = 0;
  virtual void line_release(gpiod_line* line) = 0;
};

/// The real thing: forwards to libc and libgpiod.
class RealSys final : public Sys {
 public:
  int open(const char* path, int flags) override;
  int close(int fd) override;
  int ioctl(int fd, unsigned long request, void* arg) override;
  ssize_t read(int fd, void* buf, size_t n) override;
  ssize_t write(int fd, const void* buf, size_t n) override;
  int poll(struct pollfd* fds, nfds_t n, int timeout_ms) override;
  int tcgetattr(int fd, struct termios* t) override;
  int tcsetattr(int fd, int when, const struct termios* t) override;
  int fstat(int fd, struct stat* st) override;
  [[nodiscard]] int last_errno() const override;
  gpiod_chip* chip_open_by_name(const char* name) override;
  void chip_close(gpiod_chip* chip) override;
  gpiod_line* chip_get_line(gpiod_chip* chip, unsigned int offset) override;
  int line_request_rising_edge_events(gpiod_line* line, const char* consumer) override;
  int line_event_wait(gpiod_line* line, const struct timespec* timeout) override;
  int line_event_read(gpiod_line* line, gpiod_line_event* event) override;
  void line_release(gpiod_line* line) override;
};

}  // namespace hal::lnx
