// A record that survives power loss: two slots A and B, each holding
//   [magic u32 'MRGS'][sequence u32][version u16][length u16][payload ...][crc32 u32]
// (little-endian, CRC-32 of everything before it). A store writes the slot that does not hold
// the newest valid record, with the next sequence number; a load takes the valid slot with
// the newer sequence (serial-number arithmetic, so it wraps). A write cut off at any byte
// leaves that slot invalid (its CRC fails) and the other slot, the previous record, intact.
// Slot A starts at 0, slot B at capacity/2; a backend gets one write() per store, covering one
// whole slot (flash backends erase that slot's sector and nothing else).
// An erase stores an empty tombstone (version 0, no payload) the same way, so erasing is
// power-loss safe too: until the tombstone is complete the old record still loads.
// A legacy single record ('MRGC' framing of hal/storage.hpp) in slot A loads as sequence 0.
//
// The parsing is pure functions over bytes (parse_slot, pick) for the fuzzer and the tests.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/span.hpp"
#include "hal/status.hpp"
#include "hal/storage.hpp"

namespace calib::ab {

constexpr std::uint32_t kMagic = 0x5347524Du;  // "MRGS" little-endian
constexpr std::size_t kHeader = 12;
constexpr std::size_t kTrailer = 4;
constexpr std::size_t kMaxPayload = 256;
constexpr std::size_t kMaxSlot = kHeader + kMaxPayload + kTrailer;
constexpr std::uint16_t kTombstone = 0;  ///< version of an erase record

struct Slot {
  hal::Status status = hal::Status::NotFound;  ///< Ok, NotFound (blank), Corrupt
  std::uint32_t seq = 0;
  std::uint16_t version = 0;
  bool legacy = false;
  hal::ConstBytes payload;  ///< points into the parsed bytes
};

/// Parses one slot's bytes. NotFound: no magic (erased, blank, never written); Corrupt: a
/// magic but a bad length or CRC (a torn write).
[[nodiscard]] Slot parse_slot(hal::ConstBytes bytes);

struct Pick {
  hal::Status status = hal::Status::NotFound;  ///< Ok, NotFound (both blank or erased), Corrupt
  int slot = -1;        ///< 0 = A, 1 = B: the slot chosen (−1 none)
  Slot record;
  int next_slot = 0;    ///< where the next store goes
  std::uint32_t next_seq = 1;
};
/// The newest valid of two slots. A tombstone that is newest gives NotFound (erased);
/// Corrupt only when neither slot is valid and one shows a torn write.
[[nodiscard]] Pick pick(hal::ConstBytes a, hal::ConstBytes b);

/// Slot size for a storage (capacity/2, at most kMaxSlot).
[[nodiscard]] std::size_t slot_size(const hal::Storage& st);

/// Loads the newest record into out (length in *len, version in *version). Errors as pick(),
/// InvalidArg when out is too small, or the storage's read error.
[[nodiscard]] hal::Status load(hal::Storage& st, std::uint16_t* version, hal::Bytes out,
                               std::size_t* len, std::uint32_t* seq = nullptr);
/// Stores payload with version (≠ kTombstone) into the slot not holding the newest record.
[[nodiscard]] hal::Status store(hal::Storage& st, std::uint16_t version, hal::ConstBytes payload);
/// Stores a tombstone: afterwards load() gives NotFound.
[[nodiscard]] hal::Status erase(hal::Storage& st);

/// Builds a slot image (for backends and tests); returns its length (0 if it does not fit).
std::size_t build_slot(std::uint32_t seq, std::uint16_t version, hal::ConstBytes payload,
                       hal::Bytes out);

}  // namespace calib::ab
