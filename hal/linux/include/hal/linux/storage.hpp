// Linux backend of hal/storage.hpp: hal::Storage in a small file.
#pragma once

#include <cstddef>

#include "hal/storage.hpp"

namespace hal::lnx {

/// A small file as persistent storage (absent file: blank, reads 0xFF). A write replaces the
/// whole file atomically: PATH.tmp, fsync, rename over PATH, fsync of the folder.
class FileStorage final : public Storage {
 public:
  FileStorage(const char* path, std::size_t capacity) : path_(path), capacity_(capacity) {}
  [[nodiscard]] std::size_t capacity() const override { return capacity_; }
  Status read(std::size_t offset, Bytes out) override;
  Status write(std::size_t offset, ConstBytes data) override;

 private:
  const char* path_;
  std::size_t capacity_;
};

}  // namespace hal::lnx
