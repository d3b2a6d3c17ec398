// The calibration JSON (see calfile.hpp and docs/calibration.md).
#include "marg_calibrate/calfile.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace marg_calibrate {
namespace {

using nlohmann::json;

json arr3(const calib::V3& v) {
  return json::array({static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2])});
}
json mat3(const float (&m)[9]) {
  json a = json::array();
  for (int i = 0; i < 3; ++i)
    a.push_back(json::array({static_cast<double>(m[3 * i]), static_cast<double>(m[3 * i + 1]),
                             static_cast<double>(m[3 * i + 2])}));
  return a;
}
json dirs(std::uint32_t mask) {
  json a = json::array();
  for (int d = 0; d < calib::kDirections; ++d)
    if ((mask >> d) & 1u) a.push_back(calib::direction_name(d));
  return a;
}

bool get3(const json& j, const char* key, double (&out)[3], std::string& err) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_array() || it->size() != 3) {
    err = std::string(key) + ": expected an array of 3 numbers";
    return false;
  }
  for (std::size_t i = 0; i < 3; ++i) {
    if (!(*it)[i].is_number()) {
      err = std::string(key) + ": expected numbers";
      return false;
    }
    out[i] = (*it)[i].get<double>();
    if (!std::isfinite(out[i])) {
      err = std::string(key) + ": not finite";
      return false;
    }
  }
  return true;
}
bool get33(const json& j, const char* key, double (&out)[3][3], std::string& err) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_array() || it->size() != 3) {
    err = std::string(key) + ": expected 3 rows of 3 numbers";
    return false;
  }
  for (std::size_t i = 0; i < 3; ++i) {
    const json& row = (*it)[i];
    if (!row.is_array() || row.size() != 3) {
      err = std::string(key) + ": expected 3 rows of 3 numbers";
      return false;
    }
    for (std::size_t k = 0; k < 3; ++k) {
      if (!row[k].is_number() || !std::isfinite(row[k].get<double>())) {
        err = std::string(key) + ": expected finite numbers";
        return false;
      }
      out[i][k] = row[k].get<double>();
    }
  }
  return true;
}
bool ok_part(const json& j, const char* part) {
  const auto it = j.find(part);
  return it != j.end() && it->is_object() && it->value("status", std::string()) == "ok";
}

marg_host::Vec3d mul(const double (&r)[3][3], const marg_host::Vec3d& v) {
  return {r[0][0] * v.x() + r[0][1] * v.y() + r[0][2] * v.z(), r[1][0] * v.x() + r[1][1] * v.y() + r[1][2] * v.z(),
          r[2][0] * v.x() + r[2][1] * v.y() + r[2][2] * v.z()};
}

}  // namespace

marg_host::Vec3d CalFile::mag(const marg_host::Vec3d& m) const {
  marg_host::Vec3d d = mul(mag_mount, m);
  if (!has_mag) return d;
  for (int i = 0; i < 3; ++i) d[i] -= hard_iron_uT[i];
  return mul(soft_iron, d);
}
marg_host::Vec3d CalFile::acc(const marg_host::Vec3d& a) const {
  marg_host::Vec3d d = mul(imu_mount, a);
  if (!has_acc) return d;
  for (int i = 0; i < 3; ++i) d[i] = acc_scale[i] * (d[i] - acc_offset_m_s2[i]);
  return d;
}
marg_host::Vec3d CalFile::gyro(const marg_host::Vec3d& w) const {
  marg_host::Vec3d d = mul(imu_mount, w);
  if (!has_gyro) return d;
  for (int i = 0; i < 3; ++i) d[i] -= gyro_bias_rad_s[i];
  return d;
}
void CalFile::apply(marg_host::Recording& rec) const {
  for (marg_host::RecordingRow& row : rec.rows) {
    row.mag = mag(row.mag);
    row.acc = acc(row.acc);
    row.gyr = gyro(row.gyr);
  }
}

std::string to_json(const Report& r) {
  json j;
  j["format"] = "marg-calibration";
  j["version"] = 1;
  j["model"] = "m_cal = S (R_mag m_raw - h); a_cal = diag(k) (R_imu a_raw - o); w_cal = R_imu w_raw - b";
  j["source"] = r.source;
  j["rows"] = r.rows;
  j["mounting"] = {{"imu", mat3(r.imu_mount.r)}, {"mag", mat3(r.mag_mount.r)}};
  const calib::MagResult& m = r.mag;
  char reason[200];
  calib::describe(m, r.mag_settings, reason, sizeof reason);
  json mj = {{"status", m.ok() ? "ok" : "refused"},
             {"reason", m.ok() ? "" : reason},
             {"refusal", calib::to_string(m.refusal)},
             {"coverage", static_cast<double>(m.coverage)},
             {"missing", dirs(m.missing)},
             {"points", m.points},
             {"outliers", m.outliers},
             {"samples", r.mag_samples}};
  if (m.refusal != calib::MagRefusal::TooFewPoints && m.refusal != calib::MagRefusal::IllConditioned &&
      m.refusal != calib::MagRefusal::NotEllipsoid) {
    mj["hard_iron_uT"] = arr3(m.hard_iron_uT);
    mj["soft_iron"] = mat3(m.soft_iron);
    mj["field_uT"] = static_cast<double>(m.field_uT);
    mj["axis_ratio"] = static_cast<double>(m.axis_ratio);
    mj["residual_before_uT"] = static_cast<double>(m.residual_before_uT);
    mj["residual_after_uT"] = static_cast<double>(m.residual_after_uT);
    mj["norm_spread_before"] = static_cast<double>(m.spread_before);
    mj["norm_spread_after"] = static_cast<double>(m.spread_after);
    if (m.dip_points > 0) {
      mj["dip_deg"] = static_cast<double>(m.dip_deg);
      mj["dip_spread_deg"] = static_cast<double>(m.dip_spread_deg);
    }
  }
  j["mag"] = mj;
  json gj = {{"status", r.gyro_ok ? "ok" : "refused"},
             {"windows", r.gyro_windows},
             {"still_windows", r.gyro_still_windows}};
  if (r.gyro_ok) gj["bias_rad_s"] = arr3(r.gyro_bias_rad_s);
  else gj["reason"] = std::string("no still window (most common: ") + calib::to_string(r.gyro_typical_refusal) + ")";
  j["gyro"] = gj;
  const calib::AccResult& a = r.acc;
  char areason[120];
  calib::describe(a, areason, sizeof areason);
  json aj = {{"status", a.ok() ? "ok" : "refused"}, {"poses", a.poses}, {"missing", dirs(a.missing)}};
  if (!a.ok()) aj["reason"] = areason;
  else {
    aj["offset_m_s2"] = arr3(a.offset_m_s2);
    aj["scale"] = arr3(a.scale);
    aj["residual_before_m_s2"] = static_cast<double>(a.residual_before_m_s2);
    aj["residual_after_m_s2"] = static_cast<double>(a.residual_after_m_s2);
  }
  j["acc"] = aj;
  return j.dump(2) + "\n";
}

CalFile to_calfile(const Report& r) {
  CalFile c;
  for (int i = 0; i < 9; ++i) {
    c.imu_mount[i / 3][i % 3] = static_cast<double>(r.imu_mount.r[i]);
    c.mag_mount[i / 3][i % 3] = static_cast<double>(r.mag_mount.r[i]);
  }
  if (r.mag.ok()) {
    c.has_mag = true;
    for (int i = 0; i < 3; ++i) c.hard_iron_uT[i] = static_cast<double>(r.mag.hard_iron_uT[i]);
    for (int i = 0; i < 9; ++i) c.soft_iron[i / 3][i % 3] = static_cast<double>(r.mag.soft_iron[i]);
  }
  if (r.gyro_ok) {
    c.has_gyro = true;
    for (int i = 0; i < 3; ++i) c.gyro_bias_rad_s[i] = static_cast<double>(r.gyro_bias_rad_s[i]);
  }
  if (r.acc.ok()) {
    c.has_acc = true;
    for (int i = 0; i < 3; ++i) {
      c.acc_offset_m_s2[i] = static_cast<double>(r.acc.offset_m_s2[i]);
      c.acc_scale[i] = static_cast<double>(r.acc.scale[i]);
    }
  }
  return c;
}

bool read_calfile(const std::string& path, CalFile& out, std::string& err) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    err = path + ": cannot open";
    return false;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  json j;
  try {
    j = json::parse(ss.str());
  } catch (const json::parse_error& e) {
    err = path + ": not JSON (byte " + std::to_string(e.byte) + ")";
    return false;
  }
  if (!j.is_object() || j.value("format", std::string()) != "marg-calibration") {
    err = path + ": not a calibration file (\"format\": \"marg-calibration\" missing)";
    return false;
  }
  if (!j["version"].is_number_integer() || j["version"].get<int>() != 1) {
    err = path + ": unsupported version (this reader knows version 1)";
    return false;
  }
  CalFile c;
  std::string what;
  if (j.contains("mounting")) {
    const json& mo = j["mounting"];
    if (!mo.is_object() || !get33(mo, "imu", c.imu_mount, what) || !get33(mo, "mag", c.mag_mount, what)) {
      err = path + ": mounting." + (what.empty() ? std::string("imu/mag missing") : what);
      return false;
    }
  }
  if (ok_part(j, "mag")) {
    const json& m = j["mag"];
    if (!get3(m, "hard_iron_uT", c.hard_iron_uT, what) || !get33(m, "soft_iron", c.soft_iron, what)) {
      err = path + ": mag." + what;
      return false;
    }
    c.has_mag = true;
  }
  if (ok_part(j, "gyro")) {
    if (!get3(j["gyro"], "bias_rad_s", c.gyro_bias_rad_s, what)) {
      err = path + ": gyro." + what;
      return false;
    }
    c.has_gyro = true;
  }
  if (ok_part(j, "acc")) {
    if (!get3(j["acc"], "offset_m_s2", c.acc_offset_m_s2, what) || !get3(j["acc"], "scale", c.acc_scale, what)) {
      err = path + ": acc." + what;
      return false;
    }
    for (double s : c.acc_scale)
      if (!(s > 0.0)) {
        err = path + ": acc.scale: must be positive";
        return false;
      }
    c.has_acc = true;
  }
  out = c;
  return true;
}

}  // namespace marg_calibrate
