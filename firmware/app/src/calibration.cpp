// Calibration: see calibration.hpp. Floats are stored as IEEE-754 bit patterns,
// little-endian, assembled byte by byte.
#include "app/calibration.hpp"

#include <cmath>
#include <cstring>

#include "calib/ab_store.hpp"
#include "calib/mounting.hpp"

namespace app {
namespace {

void put_f32(std::uint8_t* p, float v) {
  std::uint32_t u = 0;
  std::memcpy(&u, &v, 4);
  hal::record::put_u32(p, u);
}
float get_f32(const std::uint8_t* p) {
  const std::uint32_t u = hal::record::get_u32(p);
  float v = 0.0f;
  std::memcpy(&v, &u, 4);
  return v;
}
drivers::Vec3f rot(const float (&r)[9], const drivers::Vec3f& v) {
  return {r[0] * v.x + r[1] * v.y + r[2] * v.z, r[3] * v.x + r[4] * v.y + r[5] * v.z,
          r[6] * v.x + r[7] * v.y + r[8] * v.z};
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
  put(imu_mount, 9);
  put(mag_mount, 9);
  hal::record::put_u32(out + k, parts);
  hal::record::put_u32(out + k + 4, created_s);
  k += 8;
  const float q[4] = {mag_coverage, mag_residual_uT, mag_field_uT, mag_dip_deg};
  put(q, 4);
}

bool Calibration::deserialise(std::uint16_t version, hal::ConstBytes in) {
  if (!((version == kVersion && in.size() == kBytes) || (version == kVersionV1 && in.size() == kBytesV1)))
    return false;
  Calibration c;
  std::size_t k = 0;
  bool ok = true;
  auto get = [&](float* v, int n) {
    for (int i = 0; i < n; ++i, k += 4) {
      v[i] = get_f32(in.data() + k);
      ok = ok && std::isfinite(v[i]);
    }
  };
  get(c.gyro_bias_rad_s, 3);
  get(c.acc_offset_m_s2, 3);
  get(c.acc_scale, 3);
  get(c.mag_hard_iron_uT, 3);
  get(c.mag_soft_iron, 9);
  if (version == kVersion) {
    get(c.imu_mount, 9);
    get(c.mag_mount, 9);
    c.parts = hal::record::get_u32(in.data() + k);
    c.created_s = hal::record::get_u32(in.data() + k + 4);
    k += 8;
    float q[4];
    get(q, 4);
    c.mag_coverage = q[0];
    c.mag_residual_uT = q[1];
    c.mag_field_uT = q[2];
    c.mag_dip_deg = q[3];
    calib::Mounting m;
    ok = ok && calib::Mounting::from_matrix(c.imu_mount, &m) && calib::Mounting::from_matrix(c.mag_mount, &m);
  } else {
    c.parts = kGyro | kAcc | kMag;  // a v1 record held all three
  }
  for (float s : c.acc_scale) ok = ok && s > 0.0f;
  if (!ok) return false;
  *this = c;
  return true;
}

drivers::Vec3f Calibration::mount_imu(const drivers::Vec3f& v) const { return rot(imu_mount, v); }
drivers::Vec3f Calibration::mount_mag(const drivers::Vec3f& v) const { return rot(mag_mount, v); }

drivers::Vec3f Calibration::gyro(const drivers::Vec3f& w0) const {
  const drivers::Vec3f w = mount_imu(w0);
  return {w.x - gyro_bias_rad_s[0], w.y - gyro_bias_rad_s[1], w.z - gyro_bias_rad_s[2]};
}

drivers::Vec3f Calibration::acc(const drivers::Vec3f& a0) const {
  const drivers::Vec3f a = mount_imu(a0);
  return {acc_scale[0] * (a.x - acc_offset_m_s2[0]), acc_scale[1] * (a.y - acc_offset_m_s2[1]),
          acc_scale[2] * (a.z - acc_offset_m_s2[2])};
}

drivers::Vec3f Calibration::mag(const drivers::Vec3f& m0) const {
  const drivers::Vec3f m = mount_mag(m0);
  const drivers::Vec3f d{m.x - mag_hard_iron_uT[0], m.y - mag_hard_iron_uT[1], m.z - mag_hard_iron_uT[2]};
  return rot(mag_soft_iron, d);
}

hal::Status parse_calibration(hal::ConstBytes slot_a, hal::ConstBytes slot_b, Calibration& cal) {
  const calib::ab::Pick p = calib::ab::pick(slot_a, slot_b);
  if (p.status != hal::Status::Ok) return p.status;
  if (p.record.version != Calibration::kVersion && p.record.version != Calibration::kVersionV1)
    return hal::Status::WrongId;
  return cal.deserialise(p.record.version, p.record.payload) ? hal::Status::Ok : hal::Status::Corrupt;
}

hal::Status load_calibration(hal::Storage& st, Calibration& cal, std::uint32_t* seq) {
  std::uint8_t buf[calib::ab::kMaxPayload] = {};
  std::uint16_t version = 0;
  std::size_t len = 0;
  const hal::Status s = calib::ab::load(st, &version, hal::Bytes(buf, sizeof buf), &len, seq);
  if (s != hal::Status::Ok) return s;
  if (version != Calibration::kVersion && version != Calibration::kVersionV1) return hal::Status::WrongId;
  return cal.deserialise(version, hal::ConstBytes(buf, len)) ? hal::Status::Ok : hal::Status::Corrupt;
}

hal::Status store_calibration(hal::Storage& st, const Calibration& cal) {
  std::uint8_t buf[Calibration::kBytes] = {};
  cal.serialise(buf);
  return calib::ab::store(st, Calibration::kVersion, hal::ConstBytes(buf, Calibration::kBytes));
}

hal::Status erase_calibration(hal::Storage& st) { return calib::ab::erase(st); }

}  // namespace app
