// Host-side stand-ins for the node's storage and output: a RAM (optionally file-backed)
// storage that starts blank (0xFF, as erased flash), and a byte sink that hands complete
// text lines to a callback.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "hal/byte_sink.hpp"
#include "hal/storage.hpp"

namespace sim {

class MemStorage final : public hal::Storage {
 public:
  explicit MemStorage(std::size_t size = 512) : data_(size, 0xFF) {}
  [[nodiscard]] std::size_t capacity() const override { return data_.size(); }
  hal::Status read(std::size_t offset, hal::Bytes out) override;
  hal::Status write(std::size_t offset, hal::ConstBytes in) override;
  [[nodiscard]] std::vector<std::uint8_t>& bytes() { return data_; }
  /// Loads a file's bytes into the storage (absent file: stays blank).
  bool load_file(const std::string& path);
  /// The sim's persistent store: loads the file (absent: blank) and from then on writes the
  /// whole image back after every write (PATH.tmp then rename, so the file is always whole).
  bool attach_file(const std::string& path);

 private:
  std::vector<std::uint8_t> data_;
  std::string file_;
};

class LineSink final : public hal::ByteSink {
 public:
  using Callback = std::function<void(const std::string& line)>;
  explicit LineSink(Callback cb) : cb_(std::move(cb)) {}
  hal::Status write(hal::ConstBytes data) override;
  [[nodiscard]] std::uint64_t bytes() const { return bytes_; }
  /// Makes the next n writes fail (fault injection on the output side).
  void fail_next(std::uint32_t n) { fail_ = n; }

 private:
  Callback cb_;
  std::string partial_;
  std::uint64_t bytes_ = 0;
  std::uint32_t fail_ = 0;
};

}  // namespace sim
