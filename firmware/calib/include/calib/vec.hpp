// The small value types of the calibration code (plain float arrays, no Eigen: the fits are
// a few fixed-size solves, and plain arrays keep the M0 image free of template weight).
#pragma once

#include <cstdint>

namespace calib {

struct V3 {
  float v[3] = {0.0f, 0.0f, 0.0f};
  constexpr float operator[](int i) const { return v[i]; }
  constexpr float& operator[](int i) { return v[i]; }
};

/// The six axis directions of a sensor frame; bit i of a direction mask is Direction i.
enum Direction : std::uint8_t { kPosX = 0, kNegX, kPosY, kNegY, kPosZ, kNegZ, kDirections };

/// "+x", "-x", ... "-z".
[[nodiscard]] const char* direction_name(int d);
/// Writes the names of the directions in mask, comma-separated ("+z, -x"; "" for none), into
/// buf (always terminated); returns the length written.
std::uint32_t direction_list(std::uint32_t mask, char* buf, std::uint32_t n);

}  // namespace calib
