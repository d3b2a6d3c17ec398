// hal::ByteSource: where the node's downlink comes from (UART RX ring, tty, pty, socket, a
// script). Never blocks: read() hands over what has arrived, up to out.size() bytes, and
// returns at once, so the sample loop can poll it once per sample with bounded work.
#pragma once

#include <cstddef>

#include "hal/span.hpp"
#include "hal/status.hpp"

namespace hal {

class ByteSource {
 public:
  virtual ~ByteSource() = default;
  /// Copies up to out.size() received bytes into out and sets n (0: nothing there).
  /// Ok, or an error (IoError: the link failed; the caller counts it and polls on).
  virtual Status read(Bytes out, std::size_t& n) = 0;
};

}  // namespace hal
