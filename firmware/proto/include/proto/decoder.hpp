// The streaming receiver side of the protocol: bytes in any chunking → good frames, with
// everything that went wrong counted. Resynchronises at every 0x00; a good frame glued
// behind garbage or behind a truncated frame (no delimiter in between) is still found, by
// trying the chunk's suffixes. Sequence gaps are tracked per node id.
// Fixed sizes, no heap: usable on a host tool, in tests and on an MCU alike (~4 KB).
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/span.hpp"
#include "proto/command.hpp"
#include "proto/frame.hpp"

namespace proto {

/// Sequence accounting for one stream (one node id).
struct SeqStats {
  std::uint32_t frames = 0;        ///< good frames
  std::uint32_t gaps = 0;          ///< places where frames were missing
  std::uint32_t lost = 0;          ///< frames missing, summed over the gaps
  std::uint32_t out_of_order = 0;  ///< sequence went back or repeated (node restart, duplicate)
  std::uint32_t last_seq = 0;
  bool seen = false;
};

class SeqTracker {
 public:
  /// Counts one good frame; returns how many frames were missing right before it.
  std::uint32_t add(std::uint32_t seq);
  [[nodiscard]] const SeqStats& stats() const { return s_; }

 private:
  SeqStats s_{};
};

struct DecoderCounters {
  std::uint64_t bytes = 0;           ///< bytes fed
  std::uint32_t frames = 0;          ///< good frames (CRC, version and length right)
  std::uint32_t crc_errors = 0;      ///< well-formed chunks whose CRC failed
  std::uint32_t malformed = 0;       ///< chunks that are no frame: bad COBS, too short/long, length
  std::uint32_t bad_version = 0;     ///< CRC good, unknown protocol version
  std::uint32_t resyncs = 0;         ///< good frames recovered from behind garbage in one chunk
  std::uint32_t skipped_at_start = 0;  ///< bytes before the first delimiter that were no frame
  std::uint32_t gaps = 0;            ///< sequence gaps, all nodes
  std::uint32_t lost = 0;            ///< frames missing by sequence number, all nodes
  std::uint32_t out_of_order = 0;
  std::uint32_t replies = 0;         ///< command replies (frame type 0x11), see take_reply()
  [[nodiscard]] std::uint32_t errors() const { return crc_errors + malformed + bad_version; }
};

class Decoder {
 public:
  /// One byte in; true when it completed a good frame, which frame() then holds.
  bool push(std::uint8_t b);
  /// All bytes in; f(const Frame&) for each good frame.
  template <typename F>
  void feed(hal::ConstBytes data, F&& f) {
    for (std::uint8_t b : data)
      if (push(b)) f(frame_);
  }
  [[nodiscard]] const Frame& frame() const { return frame_; }
  /// Frames missing right before the last good frame (its node's sequence gap).
  [[nodiscard]] std::uint32_t last_gap() const { return last_gap_; }
  [[nodiscard]] const DecoderCounters& counters() const { return c_; }
  /// A command reply frame (docs/protocol.md section 11) completed by the last push: true
  /// once per reply, which it copies out. Replies are not sample frames: push() is false.
  bool take_reply(Reply& out) {
    if (!reply_ready_) return false;
    reply_ready_ = false;
    out = reply_;
    return true;
  }
  [[nodiscard]] const SeqStats& node(std::uint8_t id) const { return nodes_[id].stats(); }
  void reset();

  /// Raw bytes of one chunk worth keeping: the longest accepted frame, COBS-encoded.
  static constexpr std::size_t kMaxEncoded = cobs_max_encoded(kMaxAcceptedFrame);

 private:
  bool end_of_chunk();
  /// Decodes raw_[start, len_) as one frame.
  ParseResult try_frame(std::size_t start, Frame& f, bool& cobs_ok) const;
  void count_bad(ParseResult why, bool cobs_ok);
  void accept(const Frame& f);
  bool try_reply();

  std::uint8_t raw_[2 * kMaxEncoded] = {};
  std::size_t len_ = 0;
  std::uint32_t chunk_bytes_ = 0;  ///< bytes in the chunk, including any dropped head
  bool truncated_ = false;  ///< the chunk was longer than raw_: its head was dropped
  bool synced_ = false;     ///< a delimiter has been seen
  Frame frame_{};
  std::uint32_t last_gap_ = 0;
  Reply reply_{};
  bool reply_ready_ = false;
  DecoderCounters c_{};
  SeqTracker nodes_[256];
};

}  // namespace proto
