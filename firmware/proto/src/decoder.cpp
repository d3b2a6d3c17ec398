// Streaming decoder: see decoder.hpp.
#include "proto/decoder.hpp"

namespace proto {

std::uint32_t SeqTracker::add(std::uint32_t seq) {
  ++s_.frames;
  std::uint32_t missing = 0;
  if (s_.seen) {
    const std::uint32_t ahead = seq - s_.last_seq;  // modulo 2^32
    if (ahead == 0u || ahead >= 0x80000000u) {
      ++s_.out_of_order;  // re-anchor: a restarted node counts on from its new numbers
    } else if (ahead > 1u) {
      missing = ahead - 1u;
      ++s_.gaps;
      s_.lost += missing;
    }
  }
  s_.seen = true;
  s_.last_seq = seq;
  return missing;
}

void Decoder::reset() {
  len_ = 0;
  chunk_bytes_ = 0;
  truncated_ = false;
  synced_ = false;
  last_gap_ = 0;
  reply_ready_ = false;
  c_ = DecoderCounters{};
  for (SeqTracker& t : nodes_) t = SeqTracker{};
}

bool Decoder::push(std::uint8_t b) {
  ++c_.bytes;
  if (b == 0u) {
    const bool got = end_of_chunk();
    len_ = 0;
    chunk_bytes_ = 0;
    truncated_ = false;
    return got;
  }
  if (len_ == sizeof raw_) {  // keep the tail: only it can still end in a frame
    for (std::size_t i = 0; i < kMaxEncoded; ++i) raw_[i] = raw_[len_ - kMaxEncoded + i];
    len_ = kMaxEncoded;
    truncated_ = true;
  }
  raw_[len_++] = b;
  ++chunk_bytes_;
  return false;
}

ParseResult Decoder::try_frame(std::size_t start, Frame& f, bool& cobs_ok) const {
  std::uint8_t buf[kMaxAcceptedFrame];
  const std::size_t n = len_ - start;
  cobs_ok = false;
  if (n > kMaxEncoded) return ParseResult::TooLong;
  // Cheap check first: the code bytes must chain exactly to the end of the chunk.
  std::size_t p = start;
  while (p < len_) p += raw_[p];
  if (p != len_) return ParseResult::TooShort;
  const std::size_t m = cobs_decode(hal::ConstBytes(raw_ + start, n), hal::Bytes(buf, sizeof buf));
  if (m == 0u) return ParseResult::TooShort;
  cobs_ok = true;
  return parse(hal::ConstBytes(buf, m), f);
}

void Decoder::count_bad(ParseResult why, bool cobs_ok) {
  if (!cobs_ok) {
    ++c_.malformed;
    return;
  }
  switch (why) {
    case ParseResult::BadCrc: ++c_.crc_errors; break;
    case ParseResult::BadVersion: ++c_.bad_version; break;
    default: ++c_.malformed; break;
  }
}

bool Decoder::try_reply() {
  std::uint8_t buf[kMaxAcceptedFrame];
  const std::size_t m = cobs_decode(hal::ConstBytes(raw_, len_), hal::Bytes(buf, sizeof buf));
  if (m == 0u || buf[0] != ftype::kReply || !parse_reply(hal::ConstBytes(buf, m), reply_)) return false;
  reply_ready_ = true;
  ++c_.replies;
  return true;
}

void Decoder::accept(const Frame& f) {
  frame_ = f;
  ++c_.frames;
  SeqTracker& t = nodes_[f.node_id];
  const std::uint32_t before = t.stats().out_of_order;
  last_gap_ = t.add(f.seq);
  if (last_gap_ > 0u) {
    ++c_.gaps;
    c_.lost += last_gap_;
  }
  if (t.stats().out_of_order != before) ++c_.out_of_order;
}

bool Decoder::end_of_chunk() {
  const bool first = !synced_;
  synced_ = true;
  if (len_ == 0u && !truncated_) return false;  // back-to-back delimiters: nothing lost
  Frame f;
  bool cobs_ok = false;
  ParseResult whole = ParseResult::TooLong;
  if (!truncated_) {
    whole = try_frame(0, f, cobs_ok);
    if (whole == ParseResult::Ok) {
      accept(f);
      return true;
    }
    // A good frame of another type: a command reply (the node delimits each one).
    if (cobs_ok && try_reply()) return false;
  }
  // A frame behind garbage or behind a cut-off frame: the longest suffix that is a frame.
  constexpr std::size_t kMinEncoded = cobs_max_encoded(kHeaderBytes + kCrcBytes);
  const std::size_t from = len_ > kMaxEncoded ? len_ - kMaxEncoded : (truncated_ ? 0u : 1u);
  for (std::size_t s = from; s + kMinEncoded <= len_; ++s) {
    bool ok = false;
    if (try_frame(s, f, ok) == ParseResult::Ok) {
      if (first) c_.skipped_at_start += chunk_bytes_ - static_cast<std::uint32_t>(len_ - s);
      else ++c_.malformed;  // what stood before it
      ++c_.resyncs;
      accept(f);
      return true;
    }
  }
  if (first) c_.skipped_at_start += chunk_bytes_;  // joined mid-frame
  else count_bad(whole, cobs_ok);
  return false;
}

}  // namespace proto
