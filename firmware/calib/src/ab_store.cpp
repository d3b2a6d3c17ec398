// A/B power-loss-safe record (see ab_store.hpp).
#include "calib/ab_store.hpp"

namespace calib::ab {
namespace {

void put_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
std::uint16_t get_u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }

// Serial-number order: a is newer than b.
bool newer(std::uint32_t a, std::uint32_t b) { return static_cast<std::int32_t>(a - b) > 0; }

}  // namespace

Slot parse_slot(hal::ConstBytes bytes) {
  Slot s;
  if (bytes.size() < 4) return s;
  const std::uint32_t magic = hal::record::get_u32(bytes.data());
  if (magic == hal::record::kMagic) {  // legacy single record: [magic][ver][len][payload][crc]
    if (bytes.size() < hal::record::kHeader + hal::record::kTrailer) {
      s.status = hal::Status::Corrupt;
      return s;
    }
    const std::size_t len = get_u16(bytes.data() + 6);
    if (len > hal::record::kMaxPayload || hal::record::kHeader + len + hal::record::kTrailer > bytes.size() ||
        hal::crc32(hal::ConstBytes(bytes.data(), hal::record::kHeader + len)) !=
            hal::record::get_u32(bytes.data() + hal::record::kHeader + len)) {
      s.status = hal::Status::Corrupt;
      return s;
    }
    s.status = hal::Status::Ok;
    s.legacy = true;
    s.seq = 0;
    s.version = get_u16(bytes.data() + 4);
    s.payload = hal::ConstBytes(bytes.data() + hal::record::kHeader, len);
    return s;
  }
  if (magic != kMagic) return s;  // blank / erased / never written
  s.status = hal::Status::Corrupt;
  if (bytes.size() < kHeader + kTrailer) return s;
  const std::size_t len = get_u16(bytes.data() + 10);
  if (len > kMaxPayload || kHeader + len + kTrailer > bytes.size()) return s;
  if (hal::crc32(hal::ConstBytes(bytes.data(), kHeader + len)) != hal::record::get_u32(bytes.data() + kHeader + len))
    return s;
  s.seq = hal::record::get_u32(bytes.data() + 4);
  s.version = get_u16(bytes.data() + 8);
  if (s.version == kTombstone && len != 0) return s;
  s.status = hal::Status::Ok;
  s.payload = hal::ConstBytes(bytes.data() + kHeader, len);
  return s;
}

Pick pick(hal::ConstBytes a, hal::ConstBytes b) {
  const Slot sa = parse_slot(a), sb = parse_slot(b);
  Pick p;
  const bool va = sa.status == hal::Status::Ok, vb = sb.status == hal::Status::Ok;
  if (va && (!vb || !newer(sb.seq, sa.seq))) {
    p.slot = 0;
    p.record = sa;
  } else if (vb) {
    p.slot = 1;
    p.record = sb;
  }
  if (p.slot < 0) {
    const bool torn = sa.status == hal::Status::Corrupt || sb.status == hal::Status::Corrupt;
    p.status = torn ? hal::Status::Corrupt : hal::Status::NotFound;
    p.next_slot = 0;
    p.next_seq = 1;
    return p;
  }
  p.status = p.record.version == kTombstone ? hal::Status::NotFound : hal::Status::Ok;
  p.next_slot = 1 - p.slot;
  p.next_seq = p.record.seq + 1;
  return p;
}

std::size_t slot_size(const hal::Storage& st) {
  const std::size_t half = st.capacity() / 2;
  return half < kMaxSlot ? half : kMaxSlot;
}

std::size_t build_slot(std::uint32_t seq, std::uint16_t version, hal::ConstBytes payload, hal::Bytes out) {
  const std::size_t n = kHeader + payload.size() + kTrailer;
  if (payload.size() > kMaxPayload || n > out.size()) return 0;
  hal::record::put_u32(out.data(), kMagic);
  hal::record::put_u32(out.data() + 4, seq);
  put_u16(out.data() + 8, version);
  put_u16(out.data() + 10, static_cast<std::uint16_t>(payload.size()));
  for (std::size_t i = 0; i < payload.size(); ++i) out[kHeader + i] = payload[i];
  hal::record::put_u32(out.data() + kHeader + payload.size(), hal::crc32(hal::ConstBytes(out.data(), kHeader + payload.size())));
  return n;
}

namespace {

struct Both {
  std::uint8_t a[kMaxSlot], b[kMaxSlot];
  std::size_t n = 0;
};

hal::Status read_both(hal::Storage& st, Both& both) {
  both.n = slot_size(st);
  if (both.n < kHeader + kTrailer) return hal::Status::InvalidArg;
  hal::Status s = st.read(0, hal::Bytes(both.a, both.n));
  if (s != hal::Status::Ok) return s;
  return st.read(st.capacity() / 2, hal::Bytes(both.b, both.n));
}

hal::Status write_next(hal::Storage& st, std::uint16_t version, hal::ConstBytes payload) {
  Both both;
  const hal::Status s = read_both(st, both);
  if (s != hal::Status::Ok) return s;
  const Pick p = pick(hal::ConstBytes(both.a, both.n), hal::ConstBytes(both.b, both.n));
  // Reuse the buffer of the slot being replaced for the new image.
  std::uint8_t* img = p.next_slot == 0 ? both.a : both.b;
  const std::size_t n = build_slot(p.next_seq, version, payload, hal::Bytes(img, both.n));
  if (n == 0) return hal::Status::InvalidArg;
  return st.write(p.next_slot == 0 ? 0 : st.capacity() / 2, hal::ConstBytes(img, n));
}

}  // namespace

hal::Status load(hal::Storage& st, std::uint16_t* version, hal::Bytes out, std::size_t* len, std::uint32_t* seq) {
  Both both;
  const hal::Status s = read_both(st, both);
  if (s != hal::Status::Ok) return s == hal::Status::InvalidArg ? hal::Status::NotFound : s;
  const Pick p = pick(hal::ConstBytes(both.a, both.n), hal::ConstBytes(both.b, both.n));
  if (p.status != hal::Status::Ok) return p.status;
  if (p.record.payload.size() > out.size()) return hal::Status::InvalidArg;
  for (std::size_t i = 0; i < p.record.payload.size(); ++i) out[i] = p.record.payload[i];
  if (len != nullptr) *len = p.record.payload.size();
  if (version != nullptr) *version = p.record.version;
  if (seq != nullptr) *seq = p.record.seq;
  return hal::Status::Ok;
}

hal::Status store(hal::Storage& st, std::uint16_t version, hal::ConstBytes payload) {
  if (version == kTombstone) return hal::Status::InvalidArg;
  return write_next(st, version, payload);
}

hal::Status erase(hal::Storage& st) { return write_next(st, kTombstone, hal::ConstBytes()); }

}  // namespace calib::ab
