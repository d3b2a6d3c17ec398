// Equal-area bins on the sphere of directions: 8 bands of latitude whose heights are chosen so
// that every one of the 80 bins (4, 8, 12, 16, 16, 12, 8, 4 per band) has the same area,
// 4π/80 sr (Archimedes: a band's area is proportional to its height in z).
#pragma once

#include <cstdint>

#include "calib/vec.hpp"

namespace calib {

struct SphereBins {
  static constexpr int kBins = 80;
  static constexpr int kBands = 8;

  /// Bin of a direction (need not be unit; non-zero). centrality in [0, 1]: 0 at the bin's
  /// centre, 1 on its edge (Chebyshev distance in the bin's own z/longitude coordinates).
  static int bin(const V3& d, float* centrality = nullptr);
  /// Unit vector of bin b's centre.
  static V3 centre(int b);
  /// Bins whose centre is within 45° of direction dir (a Direction): bit mask over kBins.
  static void cap(int dir, std::uint32_t (&mask)[3]);
  /// The same masks computed from the bin centres (what cap()'s table holds; for its test).
  static void cap_from_centres(int dir, std::uint32_t (&mask)[3]);
};

/// A set of bins as 80 bits.
struct BinSet {
  std::uint32_t w[3] = {0, 0, 0};
  void set(int b) { w[b >> 5] |= 1u << (b & 31); }
  [[nodiscard]] bool has(int b) const { return (w[b >> 5] >> (b & 31)) & 1u; }
  [[nodiscard]] int count() const;
  /// Share of all bins visited, 0..1.
  [[nodiscard]] float coverage() const { return static_cast<float>(count()) / SphereBins::kBins; }
  /// Directions (bit mask of Direction) whose 45° cap is less than min_share visited.
  [[nodiscard]] std::uint32_t missing(float min_share) const;
};

}  // namespace calib
