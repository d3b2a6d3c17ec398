// Linux backend of hal/storage.hpp (see hal/linux/storage.hpp).
#include "hal/linux/storage.hpp"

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
