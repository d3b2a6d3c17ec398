// Slerp resampling (align.hpp).
#include "marg_body/align.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace marg_body {

marg::QuatT<double> slerp(const marg::QuatT<double>& a, const marg::QuatT<double>& b_in, double u) {
  marg::QuatT<double> b = b_in;
  double d = a.dot(b);
  if (d < 0.0) {
    b = -b;
    d = -d;
  }
  if (d > 0.9995) return (a + u * (b - a)).normalized();
  const double th = std::acos(std::min(1.0, d));
  const double s = std::sin(th);
  return ((std::sin((1.0 - u) * th) / s) * a + (std::sin(u * th) / s) * b).normalized();
}

std::vector<marg::QuatT<double>> resample_slerp(const std::vector<double>& t,
                                                const std::vector<marg::QuatT<double>>& q,
                                                const std::vector<double>& grid, double max_gap_s,
                                                std::vector<Gap>* gaps) {
  const marg::QuatT<double> nan = marg::QuatT<double>::Constant(std::numeric_limits<double>::quiet_NaN());
  std::vector<marg::QuatT<double>> out(grid.size(), nan);
  if (gaps != nullptr)
    for (std::size_t i = 1; i < t.size(); ++i)
      if (t[i] - t[i - 1] > max_gap_s) gaps->push_back(Gap{t[i - 1], t[i]});
  if (t.size() < 2) return out;
  std::size_t j = 0;
  for (std::size_t g = 0; g < grid.size(); ++g) {
    const double tg = grid[g];
    if (tg < t.front() || tg > t.back()) continue;
    while (j + 1 < t.size() && t[j + 1] < tg) ++j;
    const std::size_t k = std::min(j + 1, t.size() - 1);
    if (t[k] - t[j] > max_gap_s) continue;
    const double span = t[k] - t[j];
    const double u = span > 0.0 ? (tg - t[j]) / span : 0.0;
    out[g] = slerp(q[j], q[k], std::max(0.0, std::min(1.0, u)));
  }
  return out;
}

}  // namespace marg_body
