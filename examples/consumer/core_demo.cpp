// marg::core alone: AGOF over a synthetic level, north-facing sensor at rest (NWU earth
// frame, so the orientation is the identity). Exit 0 when the filter converges there.
#include <cmath>
#include <cstdio>

#include "marg/agof.hpp"

int main() {
  marg::Agof agof(marg::AgofSettings::product_default());
  marg::MargSample s;
  s.acc = marg::Vec3(0.0f, 0.0f, 9.81f);   // +g on z at rest
  s.mag = marg::Vec3(20.0f, 0.0f, -40.0f); // north and down (northern hemisphere)
  for (int i = 0; i < 500; ++i) {
    s.t_us = i * 10000;  // 100 Hz
    (void)agof.update(s);
  }
  const marg::Quat& q = agof.orientation();
  std::printf("q = [%.6f, %.6f, %.6f, %.6f]\n", double(q[0]), double(q[1]), double(q[2]), double(q[3]));
  return std::fabs(std::fabs(q[0]) - 1.0f) < 1e-4f ? 0 : 1;
}
