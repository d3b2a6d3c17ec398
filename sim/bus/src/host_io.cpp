// MemStorage and LineSink: see host_io.hpp.
#include "sim/host_io.hpp"

#include <cstdio>
#include <fstream>
#include <iterator>

namespace sim {

hal::Status MemStorage::read(std::size_t offset, hal::Bytes out) {
  if (offset > data_.size() || out.size() > data_.size() - offset) return hal::Status::InvalidArg;
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = data_[offset + i];
  return hal::Status::Ok;
}

hal::Status MemStorage::write(std::size_t offset, hal::ConstBytes in) {
  if (offset > data_.size() || in.size() > data_.size() - offset) return hal::Status::InvalidArg;
  for (std::size_t i = 0; i < in.size(); ++i) data_[offset + i] = in[i];
  if (!file_.empty()) {
    const std::string tmp = file_ + ".tmp";
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data_.data()), static_cast<std::streamsize>(data_.size()));
    f.close();
    if (!f || std::rename(tmp.c_str(), file_.c_str()) != 0) return hal::Status::IoError;
  }
  return hal::Status::Ok;
}

bool MemStorage::attach_file(const std::string& path) {
  {
    std::ifstream probe(path, std::ios::binary);
    if (probe && !load_file(path)) return false;
  }
  file_ = path;
  return true;
}

bool MemStorage::load_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  for (std::size_t i = 0; i < bytes.size() && i < data_.size(); ++i) data_[i] = bytes[i];
  return true;
}

hal::Status LineSink::write(hal::ConstBytes data) {
  if (fail_ > 0) {
    --fail_;
    return hal::Status::Timeout;
  }
  bytes_ += data.size();
  for (std::uint8_t c : data) {
    if (c == '\n') {
      if (cb_) cb_(partial_);
      partial_.clear();
    } else {
      partial_.push_back(static_cast<char>(c));
    }
  }
  return hal::Status::Ok;
}

}  // namespace sim
