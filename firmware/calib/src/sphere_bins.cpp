// Equal-area direction bins (see sphere_bins.hpp).
#include "calib/sphere_bins.hpp"

#include <cmath>

namespace calib {
namespace {

constexpr int kPerBand[SphereBins::kBands] = {4, 8, 12, 16, 16, 12, 8, 4};
constexpr int kFirst[SphereBins::kBands] = {0, 4, 12, 24, 40, 56, 68, 76};
// Band k spans z in [kLo[k], kHi[k]): heights 2·n_k/80, so each bin has area 4π/80.
constexpr float kHi[SphereBins::kBands] = {1.0f, 0.9f, 0.7f, 0.4f, 0.0f, -0.4f, -0.7f, -0.9f};
constexpr float kLo[SphereBins::kBands] = {0.9f, 0.7f, 0.4f, 0.0f, -0.4f, -0.7f, -0.9f, -1.0f};
constexpr float kPi = 3.14159265358979f;

}  // namespace

int SphereBins::bin(const V3& d, float* centrality) {
  const float n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  const float z = n > 0.0f ? d[2] / n : 1.0f;
  int k = 0;
  while (k < kBands - 1 && z < kLo[k]) ++k;
  float u = (std::atan2(d[1], d[0]) + kPi) / (2.0f * kPi);  // [0, 1]
  if (!(u >= 0.0f)) u = 0.0f;
  if (u >= 1.0f) u = 0.0f;
  const float su = u * static_cast<float>(kPerBand[k]);
  int s = static_cast<int>(su);
  if (s >= kPerBand[k]) s = kPerBand[k] - 1;
  if (centrality != nullptr) {
    const float half_h = 0.5f * (kHi[k] - kLo[k]);
    const float dz = std::fabs(z - 0.5f * (kHi[k] + kLo[k])) / half_h;
    const float du = std::fabs(su - (static_cast<float>(s) + 0.5f)) * 2.0f;
    float c = dz > du ? dz : du;
    *centrality = c > 1.0f ? 1.0f : c;
  }
  return kFirst[k] + s;
}

V3 SphereBins::centre(int b) {
  int k = kBands - 1;
  while (k > 0 && b < kFirst[k]) --k;
  const int s = b - kFirst[k];
  const float z = 0.5f * (kHi[k] + kLo[k]);
  const float phi = (static_cast<float>(s) + 0.5f) / static_cast<float>(kPerBand[k]) * 2.0f * kPi - kPi;
  const float r = std::sqrt(1.0f - z * z);
  return {{r * std::cos(phi), r * std::sin(phi), z}};
}

void SphereBins::cap_from_centres(int dir, std::uint32_t (&mask)[3]) {
  mask[0] = mask[1] = mask[2] = 0;
  const int axis = dir / 2;
  const float sign = (dir % 2 == 0) ? 1.0f : -1.0f;
  for (int b = 0; b < kBins; ++b) {
    if (sign * centre(b)[axis] > 0.70710678f) mask[b >> 5] |= 1u << (b & 31);
  }
}

void SphereBins::cap(int dir, std::uint32_t (&mask)[3]) {
  // cap_from_centres() of each direction, as a table: 480 bin centres (sin, cos, sqrt) per
  // missing() call cost about 2 M instructions on an M0 (soft float). Test
  // SphereBins.CapTableIsTheCentresWithin45Degrees checks the table against the centres.
  static constexpr std::uint32_t kCaps[kDirections][3] = {
      {0xC0060000u, 0x6003C003u, 0x00000000u},  // +x
      {0x03801000u, 0x01C003C0u, 0x00000008u},  // -x
      {0x00300000u, 0x003C003Cu, 0x00000003u},  // +y
      {0x3C00C000u, 0x0C003C00u, 0x00000000u},  // -y
      {0x00000FFFu, 0x00000000u, 0x00000000u},  // +z
      {0x00000000u, 0x00000000u, 0x0000FFF0u},  // -z
  };
  for (int i = 0; i < 3; ++i) mask[i] = (dir >= 0 && dir < kDirections) ? kCaps[dir][i] : 0u;
}

int BinSet::count() const {
  int c = 0;
  for (std::uint32_t x : w) {
    for (; x != 0; x &= x - 1) ++c;
  }
  return c;
}

std::uint32_t BinSet::missing(float min_share) const {
  std::uint32_t out = 0;
  for (int d = 0; d < kDirections; ++d) {
    std::uint32_t cap[3];
    SphereBins::cap(d, cap);
    int in_cap = 0, seen = 0;
    for (int b = 0; b < SphereBins::kBins; ++b) {
      if (((cap[b >> 5] >> (b & 31)) & 1u) == 0) continue;
      ++in_cap;
      if (has(b)) ++seen;
    }
    if (static_cast<float>(seen) < min_share * static_cast<float>(in_cap)) out |= 1u << d;
  }
  return out;
}

}  // namespace calib
