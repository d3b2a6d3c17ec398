// Linux backend of hal/byte_source.hpp: hal::ByteSource on a tty, pty or socket, a
// non-blocking read of what has arrived. On a tty it takes the line settings the sink set
// (raw 8N1); the node reads it once per sample.
#pragma once

#include "hal/byte_source.hpp"
#include "hal/linux/sys.hpp"

namespace hal::lnx {

class SerialSource final : public ByteSource {
 public:
  explicit SerialSource(Sys& sys) : sys_(sys) {}
  ~SerialSource() override;
  SerialSource(const SerialSource&) = delete;
  SerialSource& operator=(const SerialSource&) = delete;
  /// Opens path for reading, non-blocking (NotFound if it cannot be opened).
  Status open(const char* path);
  /// Reads from an fd someone else owns (a socket); it is not closed here.
  void attach(int fd) { fd_ = fd; owned_ = false; }
  /// Ok with n = 0 when nothing has arrived; IoError when the read failed; Ok with n = 0
  /// and closed() true once the other end has hung up (a pty without a reader, EOF).
  Status read(Bytes out, std::size_t& n) override;
  [[nodiscard]] bool closed() const { return eof_; }

 private:
  Sys& sys_;
  int fd_ = -1;
  bool owned_ = false;
  bool eof_ = false;
};

}  // namespace hal::lnx
