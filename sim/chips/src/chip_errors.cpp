// Chip errors (see chip_errors.hpp).
#include "sim/chip_errors.hpp"

#include <cmath>
#include <cstdlib>
#include <vector>

#include "calib/mounting.hpp"

namespace sim {
namespace {

Vec3d mul_t(const double (&r)[3][3], const Vec3d& v) {  // Rᵀ v
  Vec3d o{};
  for (int i = 0; i < 3; ++i) o[i] = r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2];
  return o;
}
Vec3d mul(const double (&r)[3][3], const Vec3d& v) {
  Vec3d o{};
  for (int i = 0; i < 3; ++i) o[i] = r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2];
  return o;
}

bool numbers(const std::string& s, std::vector<double>& out) {
  out.clear();
  std::size_t i = 0;
  while (i <= s.size()) {
    const std::size_t j = s.find(',', i);
    const std::string t = s.substr(i, j == std::string::npos ? std::string::npos : j - i);
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (t.empty() || end == t.c_str() || *end != '\0' || !std::isfinite(v)) return false;
    out.push_back(v);
    if (j == std::string::npos) break;
    i = j + 1;
  }
  return true;
}

bool mounting(const std::string& v, double (&r)[3][3], std::string& err) {
  if (v.rfind("rpy:", 0) == 0) {
    std::vector<double> a;
    if (!numbers(v.substr(4), a) || a.size() != 3) {
      err = "rpy: needs ROLL,PITCH,YAW in degrees";
      return false;
    }
    const double d = 3.14159265358979323846 / 180.0;
    const double cr = std::cos(a[0] * d), sr = std::sin(a[0] * d), cp = std::cos(a[1] * d),
                 sp = std::sin(a[1] * d), cy = std::cos(a[2] * d), sy = std::sin(a[2] * d);
    const double m[3][3] = {{cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr},
                            {sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr},
                            {-sp, cp * sr, cp * cr}};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r[i][j] = m[i][j];
    return true;
  }
  calib::Mounting m;
  if (!calib::Mounting::from_axis_map(v.c_str(), &m)) {
    err = "a mounting is an axis map like -y,+x,+z (a proper rotation) or rpy:R,P,Y";
    return false;
  }
  for (int i = 0; i < 9; ++i) r[i / 3][i % 3] = static_cast<double>(m.r[i]);
  return true;
}

}  // namespace

const char* const kChipErrorHelp =
    "  --chip-error KEY=VALUES (repeatable): errors of the simulated chips, chip axes\n"
    "    gyro_offset_dps=X,Y,Z  acc_offset=X,Y,Z (m/s^2)  acc_scale=X,Y,Z\n"
    "    hard_iron=X,Y,Z (uT)   soft_iron=A11,A12,A13,A22,A23,A33 (symmetric) | 9 values\n"
    "    imu_mount=MAP|rpy:R,P,Y  mag_mount=MAP|rpy:R,P,Y  (MAP e.g. -y,+x,+z: board x = -chip y)\n"
    "    model: m_chip = A R^T m + b, a_chip = o + diag(s) R^T a, w_chip = R^T w + b_g\n";

Vec3d ChipErrors::gyro(const Vec3d& w) const {
  Vec3d o = mul_t(imu_mount, w);
  for (int i = 0; i < 3; ++i) o[i] += gyro_offset_rad_s[i];
  return o;
}

Vec3d ChipErrors::acc(const Vec3d& a) const {
  Vec3d o = mul_t(imu_mount, a);
  for (int i = 0; i < 3; ++i) o[i] = acc_offset_m_s2[i] + acc_scale[i] * o[i];
  return o;
}

Vec3d ChipErrors::mag(const Vec3d& m) const {
  Vec3d o = mul(mag_soft_iron, mul_t(mag_mount, m));
  for (int i = 0; i < 3; ++i) o[i] += mag_hard_iron_uT[i];
  return o;
}

bool parse_chip_error(const std::string& term, ChipErrors& e, std::string& err) {
  const std::size_t eq = term.find('=');
  if (eq == std::string::npos) {
    err = "'" + term + "': expected KEY=VALUES";
    return false;
  }
  const std::string k = term.substr(0, eq), v = term.substr(eq + 1);
  std::vector<double> n;
  auto three = [&](Vec3d& dst, double scale) {
    if (!numbers(v, n) || n.size() != 3) {
      err = k + ": needs three numbers X,Y,Z";
      return false;
    }
    for (int i = 0; i < 3; ++i) dst[i] = n[i] * scale;
    return true;
  };
  if (k == "gyro_offset_dps") return three(e.gyro_offset_rad_s, 3.14159265358979323846 / 180.0);
  if (k == "acc_offset") return three(e.acc_offset_m_s2, 1.0);
  if (k == "acc_scale") {
    if (!three(e.acc_scale, 1.0)) return false;
    for (double s : e.acc_scale)
      if (!(s > 0.5 && s < 2.0)) {
        err = "acc_scale: each scale must lie in (0.5, 2)";
        return false;
      }
    return true;
  }
  if (k == "hard_iron") return three(e.mag_hard_iron_uT, 1.0);
  if (k == "soft_iron") {
    if (!numbers(v, n) || (n.size() != 6 && n.size() != 9)) {
      err = "soft_iron: 6 numbers (A11,A12,A13,A22,A23,A33) or 9 (row-major)";
      return false;
    }
    if (n.size() == 6) n = {n[0], n[1], n[2], n[1], n[3], n[4], n[2], n[4], n[5]};
    for (int i = 0; i < 9; ++i) e.mag_soft_iron[i / 3][i % 3] = n[static_cast<std::size_t>(i)];
    return true;
  }
  if (k == "imu_mount") return mounting(v, e.imu_mount, err);
  if (k == "mag_mount") return mounting(v, e.mag_mount, err);
  err = "unknown chip error '" + k + "'";
  return false;
}

}  // namespace sim
