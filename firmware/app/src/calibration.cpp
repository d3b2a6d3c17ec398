// Calibration: see calibration.hpp. Floats are stored as IEEE-754 bit patterns,
// little-endian, assembled byte by byte.
#include "app/calibration.hpp"

#include <cmath>
#include <cstring>

namespace app {
namespace {

void put_f32(std::uint8_t* p, float v) {
  std::uint32_t u = 0;
  std::memcpy(&u, &v, 4);
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(u >> (8 * i));
}
float get_f32(const std::uint8_t* p) {
  std::uint32_t u = 0;
  for (int i = 0; i < 4; ++i) u |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  float v = 0.0f;
  std::memcpy(&v, &u, 4);
  return v;
}

}  // namespace

void Calibration::serialise(std::uint8_t (&out)[kBytes]) const {
  std::size_t k = 0;
  auto put = [&](const float* v, int n) {
    for (int i = 0; i < n; ++i, k += 4) put_f32(out + k, v[i]);
  };
  put(gyro_bias_rad_s, 3);
  put(acc_offset_m_s2, 3);
  put(acc_scale, 3);
  put(mag_hard_iron_uT, 3);
  put(mag_soft_iron, 9);
}

bool Calibration::deserialise(const std::uint8_t (&in)[kBytes]) {
  Calibration c;
  std::size_t k = 0;
  bool ok = true;
  auto get = [&](float* v, int n) {
    for (int i = 0; i < n; ++i, k += 4) {
      v[i] = get_f32(in + k);
      ok = ok && std::isfinite(v[i]);
    }
  };
  get(c.gyro_bias_rad_s, 3);
  get(c.acc_offset_m_s2, 3);
  get(c.acc_scale, 3);
  get(c.mag_hard_iron_uT, 3);
  get(c.mag_soft_iron, 9);
  for (float s : c.acc_scale) ok = ok && s > 0.0f;
  if (!ok) return false;
  *this = c;
  return true;
}

drivers::Vec3f Calibration::gyro(const drivers::Vec3f& w) const {
  return {w.x - gyro_bias_rad_s[0], w.y - gyro_bias_rad_s[1], w.z - gyro_bias_rad_s[2]};
}

drivers::Vec3f Calibration::acc(const drivers::Vec3f& a) const {
  return {acc_scale[0] * (a.x - acc_offset_m_s2[0]), acc_scale[1] * (a.y - acc_offset_m_s2[1]),
          acc_scale[2] * (a.z - acc_offset_m_s2[2])};
}

drivers::Vec3f Calibration::mag(const drivers::Vec3f& m) const {
  const float d[3] = {m.x - mag_hard_iron_uT[0], m.y - mag_hard_iron_uT[1], m.z - mag_hard_iron_uT[2]};
  const float* s = mag_soft_iron;
  return {s[0] * d[0] + s[1] * d[1] + s[2] * d[2], s[3] * d[0] + s[4] * d[1] + s[5] * d[2],
          s[6] * d[0] + s[7] * d[1] + s[8] * d[2]};
}

hal::Status load_calibration(hal::Storage& st, Calibration& cal) {
  std::uint8_t buf[Calibration::kBytes] = {};
  const hal::Status s = hal::load_record(st, Calibration::kVersion, hal::Bytes(buf, Calibration::kBytes));
  if (s != hal::Status::Ok) return s;
  return cal.deserialise(buf) ? hal::Status::Ok : hal::Status::Corrupt;
}

hal::Status store_calibration(hal::Storage& st, const Calibration& cal) {
  std::uint8_t buf[Calibration::kBytes] = {};
  cal.serialise(buf);
  return hal::store_record(st, Calibration::kVersion, hal::ConstBytes(buf, Calibration::kBytes));
}

hal::Status erase_calibration(hal::Storage& st) {
  std::uint8_t blank[32];
  for (std::uint8_t& b : blank) b = 0xFFu;
  const std::size_t n = hal::record::kHeader + Calibration::kBytes + hal::record::kTrailer;
  for (std::size_t off = 0; off < n && off < st.capacity(); off += sizeof blank) {
    const std::size_t k = n - off < sizeof blank ? n - off : sizeof blank;
    const hal::Status s = st.write(off, hal::ConstBytes(blank, k));
    if (s != hal::Status::Ok) return s;
  }
  return hal::Status::Ok;
}

}  // namespace app
