// Mounting alignment of one chip: the rotation R that takes the chip's axes to the board's,
// v_board = R · v_chip, applied to the chip's readings before any calibration or filter.
// Set either as an axis map ("-y,+x,+z": board x = −chip y, board y = +chip x, board z = +chip z)
// or as a rotation matrix (row-major), both checked to be a proper rotation (det +1).
#pragma once

#include "calib/vec.hpp"

namespace calib {

struct Mounting {
  float r[9] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f};

  [[nodiscard]] static Mounting identity() { return Mounting{}; }
  /// Parses an axis map (three comma-separated signed axes, sign optional, spaces allowed).
  /// False (and *out unchanged) when malformed, an axis repeats, or it is a reflection.
  [[nodiscard]] static bool from_axis_map(const char* spec, Mounting* out);
  /// False when r is not orthonormal within 1e-3 or det r is not +1.
  [[nodiscard]] static bool from_matrix(const float (&m)[9], Mounting* out);
  [[nodiscard]] bool is_identity() const;
  [[nodiscard]] V3 apply(const V3& v) const {
    return {{r[0] * v[0] + r[1] * v[1] + r[2] * v[2], r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
             r[6] * v[0] + r[7] * v[1] + r[8] * v[2]}};
  }
};

}  // namespace calib
