// marg/float_bits.hpp: the bit-pattern tests give exactly the float comparisons they replace.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "marg/float_bits.hpp"

namespace {

std::vector<float> float_bits_values() {
  using L = std::numeric_limits<float>;
  std::vector<float> v = {0.0f, -0.0f, L::denorm_min(), -L::denorm_min(), L::min(), 1.0f, -1.0f, 1.25f,
                          2000.0f, 34.906586f, L::max(), -L::max(), L::infinity(), -L::infinity(),
                          L::quiet_NaN(), -L::quiet_NaN()};
  std::mt19937 rng(15);
  for (int i = 0; i < 2000; ++i) {  // any bit pattern: NaNs with payloads included
    const std::uint32_t u = static_cast<std::uint32_t>(rng());
    float f = 0.0f;
    std::memcpy(&f, &u, sizeof f);
    v.push_back(f);
  }
  return v;
}

TEST(FloatBits, FiniteAndOrderAsTheFloatComparisons) {
  namespace fb = marg::float_bits;
  const std::vector<float> vals = float_bits_values();
  for (float a : vals) {
    EXPECT_EQ(fb::finite(a), std::isfinite(a)) << a;
    EXPECT_EQ(fb::abs_bits(a) >= fb::kInf, !std::isfinite(a)) << a;
    for (float lim : {-1.0f, -0.0f, 0.0f, 1e-30f, 2.5f, 2000.0f, std::numeric_limits<float>::infinity(),
                      std::numeric_limits<float>::quiet_NaN()}) {
      if (!std::isfinite(a)) continue;  // callers compare only finite |v_i| with a limit
      EXPECT_EQ(fb::abs_bits(a) > fb::limit_bits(lim), lim > 0.0f && std::fabs(a) > lim) << a << " " << lim;
      EXPECT_EQ(fb::abs_bits(a) >= fb::limit_bits(lim), lim > 0.0f && std::fabs(a) >= lim) << a << " " << lim;
    }
  }
  for (std::size_t i = 0; i + 2 < vals.size(); i += 3) {
    const marg::Vec3 v(vals[i], vals[i + 1], vals[i + 2]);
    EXPECT_EQ(fb::finite(v), v.allFinite()) << v.transpose();
    if (v.allFinite()) {
      const float m = v.cwiseAbs().maxCoeff();
      EXPECT_EQ(fb::max_abs_bits(v), fb::abs_bits(m)) << v.transpose();
    }
  }
}

}  // namespace
