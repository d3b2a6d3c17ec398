// Linux backend of hal/storage.hpp (see hal/linux/storage.hpp).
#include "hal/linux/storage.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>

namespace hal::lnx {

Status FileStorage::read(std::size_t offset, Bytes out) {
  if (offset > capacity_ || out.size() > capacity_ - offset) return Status::InvalidArg;
  for (auto& b : out) b = 0xFF;
  std::FILE* f = std::fopen(path_, "rb");
  if (f == nullptr) return Status::Ok;  // blank
  if (std::fseek(f, static_cast<long>(offset), SEEK_SET) == 0) (void)std::fread(out.data(), 1, out.size(), f);
  std::fclose(f);
  return Status::Ok;
}

// Atomic replacement: the new image goes to PATH.tmp, is fsync'ed, renamed over PATH, and the
// folder is fsync'ed, so after a power loss the file is the old image or the new one, whole.
// (The A/B slots of calib/ab_store.hpp on top make a torn image harmless anyway.)
Status FileStorage::write(std::size_t offset, ConstBytes data) {
  if (offset > capacity_ || data.size() > capacity_ - offset) return Status::InvalidArg;
  std::uint8_t img[1024];
  if (capacity_ > sizeof img) return Status::InvalidArg;
  if (read(0, Bytes(img, capacity_)) != Status::Ok) return Status::IoError;
  for (std::size_t i = 0; i < data.size(); ++i) img[offset + i] = data[i];
  char tmp[512];
  const int n = std::snprintf(tmp, sizeof tmp, "%s.tmp", path_);
  if (n < 0 || static_cast<std::size_t>(n) >= sizeof tmp) return Status::InvalidArg;
  const int fd = ::open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return Status::IoError;
  std::size_t done = 0;
  while (done < capacity_) {
    const ssize_t w = ::write(fd, img + done, capacity_ - done);
    if (w <= 0) break;
    done += static_cast<std::size_t>(w);
  }
  const bool synced = done == capacity_ && ::fsync(fd) == 0;
  if (::close(fd) != 0 || !synced || ::rename(tmp, path_) != 0) {
    (void)::unlink(tmp);
    return Status::IoError;
  }
  // The rename itself is durable only once the folder is.
  char dir[512];
  std::snprintf(dir, sizeof dir, "%s", path_);
  char* slash = std::strrchr(dir, '/');
  if (slash == nullptr) std::snprintf(dir, sizeof dir, ".");
  else if (slash == dir) slash[1] = '\0';
  else *slash = '\0';
  const int dfd = ::open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    (void)::close(dfd);
  }
  return Status::Ok;
}

}  // namespace hal::lnx
