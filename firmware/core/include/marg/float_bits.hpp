// Comparisons of |v_i| as IEEE-754 bit patterns, shared by the float core's input checks and
// the hard-iron estimate: for non-negative floats (NaN aside) the unsigned order of the bit
// patterns is the order of the values, +inf is 0x7f800000 and every NaN is above it. The
// results are exactly those of the float comparisons, in integer instructions (on the
// Cortex-M4F a float compare is a compare, a status transfer and a branch).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "marg/conventions.hpp"

namespace marg::float_bits {

constexpr std::uint32_t kInf = 0x7f800000u;
constexpr std::uint32_t kNoLimit = 0xffffffffu;  ///< never exceeded by a finite |v_i|

inline std::uint32_t abs_bits(float f) {
  std::uint32_t u = 0;
  std::memcpy(&u, &f, sizeof u);
  return u & 0x7fffffffu;
}

/// The bits of a limit that applies when it is > 0 (|v_i| > limit, |v_i| ≥ limit); else none.
inline std::uint32_t limit_bits(float limit) { return limit > 0.0f ? abs_bits(limit) : kNoLimit; }

/// The bits of the largest |v_i|; ≥ kInf exactly when v is not finite (Eigen's allFinite()).
inline std::uint32_t max_abs_bits(const Vec3& v) {
  return std::max(abs_bits(v[0]), std::max(abs_bits(v[1]), abs_bits(v[2])));
}

inline bool finite(float f) { return abs_bits(f) < kInf; }
inline bool finite(const Vec3& v) { return max_abs_bits(v) < kInf; }

}  // namespace marg::float_bits
