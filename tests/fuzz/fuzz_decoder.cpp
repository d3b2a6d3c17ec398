// libFuzzer harness: the streaming frame decoder (COBS + frame parser + sequence tracking)
// on arbitrary bytes, fed in the chunking the input's first byte chooses.
// Checks: every frame it reports is a valid frame that re-encodes and re-parses to itself;
// its counters account for every byte and frame; COBS encode → decode is the identity.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_check.hpp"
#include "proto/cobs.hpp"
#include "proto/decoder.hpp"
#include "proto/frame.hpp"

namespace {

bool same(const proto::Frame& a, const proto::Frame& b) {
  bool eq = a.version == b.version && a.node_id == b.node_id && a.blocks == b.blocks &&
            a.seq == b.seq && a.t_us == b.t_us && a.flags == b.flags;
  for (int i = 0; i < 4; ++i) eq = eq && a.q[i] == b.q[i];
  for (int i = 0; i < 3; ++i)
    eq = eq && a.acc[i] == b.acc[i] && a.gyr[i] == b.gyr[i] && a.mag[i] == b.mag[i] &&
         a.gyro_bias[i] == b.gyro_bias[i];
  return eq;
}

void check_frame(const proto::Frame& f) {
  FUZZ_CHECK(f.version == proto::kVersion);
  // Unknown blocks are skipped by the receiver: re-encode only the known ones.
  proto::Frame known = f;
  known.blocks = static_cast<std::uint8_t>(f.blocks & proto::block::kKnown);
  if ((known.blocks & proto::block::kRaw) == 0u)
    for (int i = 0; i < 3; ++i) known.acc[i] = known.gyr[i] = known.mag[i] = 0;
  if ((known.blocks & proto::block::kBias) == 0u)
    for (int i = 0; i < 3; ++i) known.gyro_bias[i] = 0;
  std::uint8_t wire[proto::kMaxWireBytes];
  const std::size_t n = proto::encode(known, hal::Bytes(wire, sizeof wire));
  FUZZ_CHECK(n == proto::wire_bytes(known.blocks));
  FUZZ_CHECK(wire[n - 1] == 0u);
  proto::Decoder d;
  int got = 0;
  d.feed(hal::ConstBytes(wire, n), [&](const proto::Frame& g) {
    FUZZ_CHECK(same(g, known));
    ++got;
  });
  FUZZ_CHECK(got == 1);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // COBS round trip of the input itself (as much as fits one encode buffer).
  {
    static std::uint8_t enc[proto::cobs_max_encoded(4096)];
    static std::uint8_t dec[4096];
    const std::size_t n = size < 4096 ? size : 4096;
    const std::size_t e = proto::cobs_encode(hal::ConstBytes(data, n), hal::Bytes(enc, sizeof enc));
    FUZZ_CHECK(e >= n + 1 && e <= proto::cobs_max_encoded(n));
    FUZZ_CHECK(std::memchr(enc, 0, e) == nullptr);
    const std::size_t back = proto::cobs_decode(hal::ConstBytes(enc, e), hal::Bytes(dec, sizeof dec));
    FUZZ_CHECK(back == n);
    FUZZ_CHECK(n == 0 || std::memcmp(dec, data, n) == 0);
    // Decoding arbitrary bytes never writes past the buffer it was given.
    std::uint8_t small[64];
    (void)proto::cobs_decode(hal::ConstBytes(data, n), hal::Bytes(small, sizeof small));
  }

  // The stream decoder: the first byte picks the chunk size (1..32 bytes per feed call).
  if (size == 0) return 0;
  const std::size_t chunk = static_cast<std::size_t>(data[0] % 32u) + 1u;
  const std::uint8_t* p = data + 1;
  std::size_t left = size - 1;
  proto::Decoder dec;
  std::uint32_t frames = 0;
  while (left > 0) {
    const std::size_t n = left < chunk ? left : chunk;
    dec.feed(hal::ConstBytes(p, n), [&](const proto::Frame& f) {
      check_frame(f);
      ++frames;
    });
    p += n;
    left -= n;
  }
  const proto::DecoderCounters& c = dec.counters();
  FUZZ_CHECK(c.bytes == size - 1);
  FUZZ_CHECK(c.frames == frames);
  // A good frame needs a header, a CRC, one COBS byte and a delimiter.
  FUZZ_CHECK(static_cast<std::uint64_t>(c.frames) * (proto::kHeaderBytes + proto::kCrcBytes + 2u) <= c.bytes);
  std::uint64_t per_node = 0, gaps = 0, lost = 0, ooo = 0;
  for (int id = 0; id < 256; ++id) {
    const proto::SeqStats& s = dec.node(static_cast<std::uint8_t>(id));
    per_node += s.frames;
    gaps += s.gaps;
    lost += s.lost;
    ooo += s.out_of_order;
    FUZZ_CHECK(s.gaps <= s.lost);
  }
  FUZZ_CHECK(per_node == c.frames);
  FUZZ_CHECK(gaps == c.gaps && lost == c.lost && ooo == c.out_of_order);
  return 0;
}
