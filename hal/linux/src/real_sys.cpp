// RealSys: the seam's production side, straight calls into libc and libgpiod.
#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>

#include "hal/linux/sys.hpp"

namespace hal::lnx {

// The mode matters only with O_CREAT (the serial sink asked for file output): rw-r--r--.
int RealSys::open(const char* path, int flags) { return ::open(path, flags, 0644); }
int RealSys::close(int fd) { return ::close(fd); }
int RealSys::ioctl(int fd, unsigned long request, void* arg) { return ::ioctl(fd, request, arg); }
ssize_t RealSys::read(int fd, void* buf, size_t n) { return ::read(fd, buf, n); }
ssize_t RealSys::write(int fd, const void* buf, size_t n) { return ::write(fd, buf, n); }
int RealSys::poll(struct pollfd* fds, nfds_t n, int timeout_ms) { return ::poll(fds, n, timeout_ms); }
int RealSys::tcgetattr(int fd, struct termios* t) { return ::tcgetattr(fd, t); }
int RealSys::tcsetattr(int fd, int when, const struct termios* t) { return ::tcsetattr(fd, when, t); }
int RealSys::fstat(int fd, struct stat* st) { return ::fstat(fd, st); }
int RealSys::last_errno() const { return errno; }
gpiod_chip* RealSys::chip_open_by_name(const char* name) { return ::gpiod_chip_open_by_name(name); }
void RealSys::chip_close(gpiod_chip* chip) { ::gpiod_chip_close(chip); }
gpiod_line* RealSys::chip_get_line(gpiod_chip* chip, unsigned int offset) {
  return ::gpiod_chip_get_line(chip, offset);
}
int RealSys::line_request_rising_edge_events(gpiod_line* line, const char* consumer) {
  return ::gpiod_line_request_rising_edge_events(line, consumer);
}
int RealSys::line_event_wait(gpiod_line* line, const struct timespec* timeout) {
  return ::gpiod_line_event_wait(line, timeout);
}
int RealSys::line_event_read(gpiod_line* line, gpiod_line_event* event) {
  return ::gpiod_line_event_read(line, event);
}
void RealSys::line_release(gpiod_line* line) { ::gpiod_line_release(line); }

}  // namespace hal::lnx
