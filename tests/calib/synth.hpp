// Synthetic sensor readings for the calibration tests: random orientations, a known field and
// gravity, and the error model u = A·m + b (soft iron A symmetric, hard iron b).
#pragma once

#include <cmath>
#include <random>

#include "calib/vec.hpp"

namespace calib_test {

struct Rot {
  double r[3][3];
  // rotation of earth vectors into the sensor frame (v_S = Rᵀ v_E for q sensor→earth)
  calib::V3 to_sensor(const double (&e)[3]) const {
    calib::V3 v;
    for (int i = 0; i < 3; ++i) v[i] = static_cast<float>(r[0][i] * e[0] + r[1][i] * e[1] + r[2][i] * e[2]);
    return v;
  }
};

inline Rot from_quat(double w, double x, double y, double z) {
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  w /= n; x /= n; y /= n; z /= n;
  return Rot{{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
              {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
              {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

inline Rot random_rot(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return from_quat(n(rng), n(rng), n(rng), n(rng));
}

/// A rotation that keeps the sensor's direction of the field within the half space where the
/// field's sensor-frame component along `axis` is ≥ 0 (for half-covered tumbles).
struct Errors {
  double A[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};  // u = A m + b
  double b[3] = {0, 0, 0};
};

inline calib::V3 distort(const calib::V3& m, const Errors& e) {
  calib::V3 u;
  for (int i = 0; i < 3; ++i) {
    double s = e.b[i];
    for (int j = 0; j < 3; ++j) s += e.A[i][j] * static_cast<double>(m[j]);
    u[i] = static_cast<float>(s);
  }
  return u;
}

// Earth field at mid latitude (NWU, µT): 20 north, 44 down → 48.3 µT, dip 65.6°.
constexpr double kField[3] = {20.0, 0.0, -44.0};
constexpr double kGravity[3] = {0.0, 0.0, 9.80665};  // what a still accelerometer reads (up)

}  // namespace calib_test
