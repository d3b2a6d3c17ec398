// Mounting alignment (see mounting.hpp).
#include "calib/mounting.hpp"

#include <cmath>

namespace calib {

bool Mounting::from_axis_map(const char* spec, Mounting* out) {
  if (spec == nullptr || out == nullptr) return false;
  Mounting m;
  for (float& x : m.r) x = 0.0f;
  int row = 0;
  bool used[3] = {false, false, false};
  const char* p = spec;
  while (row < 3) {
    while (*p == ' ') ++p;
    float sign = 1.0f;
    if (*p == '+' || *p == '-') {
      sign = *p == '-' ? -1.0f : 1.0f;
      ++p;
    }
    int axis = -1;
    if (*p == 'x' || *p == 'X') axis = 0;
    else if (*p == 'y' || *p == 'Y') axis = 1;
    else if (*p == 'z' || *p == 'Z') axis = 2;
    if (axis < 0 || used[axis]) return false;
    used[axis] = true;
    ++p;
    m.r[3 * row + axis] = sign;
    ++row;
    while (*p == ' ') ++p;
    if (row < 3) {
      if (*p != ',') return false;
      ++p;
    }
  }
  if (*p != '\0') return false;
  return from_matrix(m.r, out);
}

bool Mounting::from_matrix(const float (&m)[9], Mounting* out) {
  if (out == nullptr) return false;
  for (float x : m)
    if (!std::isfinite(x)) return false;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      float d = 0.0f;
      for (int k = 0; k < 3; ++k) d += m[3 * i + k] * m[3 * j + k];
      if (std::fabs(d - (i == j ? 1.0f : 0.0f)) > 1e-3f) return false;
    }
  const float det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                    m[2] * (m[3] * m[7] - m[4] * m[6]);
  if (std::fabs(det - 1.0f) > 1e-3f) return false;
  for (int i = 0; i < 9; ++i) out->r[i] = m[i];
  return true;
}

bool Mounting::is_identity() const {
  for (int i = 0; i < 9; ++i)
    if (r[i] != ((i % 4 == 0) ? 1.0f : 0.0f)) return false;
  return true;
}

}  // namespace calib
