// CRC-16/CCITT-FALSE: see crc16.hpp. Table-driven, one byte per step (the table, 512 bytes of
// flash, is built at compile time from the polynomial); the check value test in
// tests/stream/proto_test.cpp pins it.
#include "proto/crc16.hpp"

#include <array>

namespace proto {
namespace {

constexpr std::array<std::uint16_t, 256> make_table() {
  std::array<std::uint16_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    std::uint16_t crc = static_cast<std::uint16_t>(i << 8);
    for (int k = 0; k < 8; ++k) {
      const bool top = (crc & 0x8000u) != 0u;
      crc = static_cast<std::uint16_t>(crc << 1);
      if (top) crc = static_cast<std::uint16_t>(crc ^ 0x1021u);
    }
    t[i] = crc;
  }
  return t;
}

constexpr std::array<std::uint16_t, 256> kTable = make_table();

}  // namespace

std::uint16_t crc16_ccitt_false(hal::ConstBytes data, std::uint16_t crc) {
  for (std::uint8_t b : data)
    crc = static_cast<std::uint16_t>((crc << 8) ^ kTable[static_cast<std::uint8_t>((crc >> 8) ^ b)]);
  return crc;
}

}  // namespace proto
