// marg-calibrate's computation and text report (see calibrate.hpp).
#include "marg_calibrate/calibrate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

namespace marg_calibrate {
namespace {

calib::V3 v3(const marg_host::Vec3d& v) {
  return {{static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())}};
}

std::string fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}

std::string vec(const calib::V3& v, const char* f = "%.4f") {
  return "(" + fmt(f, static_cast<double>(v[0])) + ", " + fmt(f, static_cast<double>(v[1])) + ", " +
         fmt(f, static_cast<double>(v[2])) + ")";
}

}  // namespace

Report calibrate(const marg_host::Recording& rec, const Options& opt) {
  Report r;
  r.source = rec.path;
  r.rows = rec.rows.size();
  r.mag_settings = opt.mag;
  r.imu_mount = opt.imu_mount;
  r.mag_mount = opt.mag_mount;
  calib::MagCalibrator mag(opt.mag);
  calib::AccCalibrator acc(opt.acc);
  calib::GyroCalibrator gyro(opt.gyro);
  std::vector<calib::V3> biases;
  std::map<calib::GyroRefusal, int> refusals;
  if (rec.rows.empty()) {
    r.mag = mag.fit();
    r.acc = acc.fit();
    return r;
  }
  const double t0 = rec.rows.front().t_s;
  auto fresh_mag = [](const marg_host::RecordingRow& row, marg_host::Vec3d& prev) {
    const bool fresh = row.mag_new == 1 || (row.mag_new < 0 && row.mag != prev);
    prev = row.mag;
    return fresh;
  };
  // Pass 1: accelerometer poses and gyro still windows.
  marg_host::Vec3d prev_mag = marg_host::Vec3d::Constant(std::nan(""));
  for (const marg_host::RecordingRow& row : rec.rows) {
    const auto t_us = static_cast<std::uint64_t>(std::llround((row.t_s - t0) * 1e6));
    const calib::V3 w = opt.imu_mount.apply(v3(row.gyr)), a = opt.imu_mount.apply(v3(row.acc));
    const calib::V3 m = opt.mag_mount.apply(v3(row.mag));
    const bool fresh = fresh_mag(row, prev_mag);
    (void)acc.add(t_us, a, w);
    if (gyro.add(t_us, w, a, fresh ? &m : nullptr)) {
      const calib::GyroResult g = gyro.result();
      ++r.gyro_windows;
      ++refusals[g.refusal];
      if (g.ok()) biases.push_back(g.bias_rad_s);
      gyro.reset();
    }
  }
  r.acc = acc.fit();
  // Pass 2: the magnetometer, with the accelerometer calibrated when it could be (the dip
  // is measured against it: 0.3 m/s² of offset would tilt "up" by ~2°).
  prev_mag = marg_host::Vec3d::Constant(std::nan(""));
  for (const marg_host::RecordingRow& row : rec.rows) {
    if (!fresh_mag(row, prev_mag)) continue;
    calib::V3 a = opt.imu_mount.apply(v3(row.acc));
    if (r.acc.ok())
      for (int i = 0; i < 3; ++i) a[i] = r.acc.scale[i] * (a[i] - r.acc.offset_m_s2[i]);
    mag.add(opt.mag_mount.apply(v3(row.mag)), &a);
    ++r.mag_samples;
  }
  r.mag = mag.fit();
  for (int i = 0; i < acc.poses(); ++i) r.acc_poses.push_back(acc.pose(i));
  r.gyro_still_windows = static_cast<int>(biases.size());
  r.gyro_ok = !biases.empty();
  if (r.gyro_ok) {
    for (int k = 0; k < 3; ++k) {
      std::vector<float> v;
      for (const calib::V3& b : biases) v.push_back(b[k]);
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      r.gyro_bias_rad_s[k] = v[v.size() / 2];
    }
  }
  int most = 0;
  for (const auto& [why, count] : refusals)
    if (why != calib::GyroRefusal::None && count > most) {
      most = count;
      r.gyro_typical_refusal = why;
    }
  return r;
}

std::string text_report(const Report& r) {
  std::string s;
  s += "marg-calibrate: " + r.source + ": " + std::to_string(r.rows) + " rows, " +
       std::to_string(r.mag_samples) + " magnetometer samples\n";
  s += "model: m_cal = S (m_raw - h);  a_cal = diag(k) (a_raw - o);  w_cal = w_raw - b  (after mounting)\n";
  const calib::MagResult& m = r.mag;
  char line[200];
  calib::describe(m, r.mag_settings, line, sizeof line);
  s += "\nmagnetometer: " + std::string(m.ok() ? "ok" : "REFUSED") + " - " + line + "\n";
  s += "  coverage        " + fmt("%.0f", 100.0 * static_cast<double>(m.coverage)) + "% of 80 equal-area direction bins";
  char miss[40];
  calib::direction_list(m.missing, miss, sizeof miss);
  s += m.missing != 0 ? std::string(", missing ") + miss + "\n" : std::string(", no direction missing\n");
  s += "  points          " + std::to_string(m.points) + " used, " + std::to_string(m.outliers) + " outliers dropped\n";
  if (m.refusal != calib::MagRefusal::TooFewPoints && m.refusal != calib::MagRefusal::IllConditioned &&
      m.refusal != calib::MagRefusal::NotEllipsoid) {
    s += "  hard iron h     " + vec(m.hard_iron_uT, "%.2f") + " uT\n";
    s += "  soft iron S     ";
    for (int i = 0; i < 3; ++i) {
      if (i > 0) s += "                  ";
      s += "[" + fmt("%8.5f", static_cast<double>(m.soft_iron[3 * i])) + " " +
           fmt("%8.5f", static_cast<double>(m.soft_iron[3 * i + 1])) + " " +
           fmt("%8.5f", static_cast<double>(m.soft_iron[3 * i + 2])) + "]\n";
    }
    s += "  field norm      " + fmt("%.2f", static_cast<double>(m.field_uT)) + " uT (axis ratio " +
         fmt("%.3f", static_cast<double>(m.axis_ratio)) + ")\n";
    s += "  residual        " + fmt("%.2f", static_cast<double>(m.residual_before_uT)) + " uT before, " +
         fmt("%.2f", static_cast<double>(m.residual_after_uT)) + " uT after\n";
    s += "  norm spread     " + fmt("%.2f", 100.0 * static_cast<double>(m.spread_before)) + "% before, " +
         fmt("%.2f", 100.0 * static_cast<double>(m.spread_after)) + "% after\n";
    if (m.dip_points > 0)
      s += "  dip             " + fmt("%.1f", static_cast<double>(m.dip_deg)) + " deg (spread " +
           fmt("%.1f", static_cast<double>(m.dip_spread_deg)) + " deg over " + std::to_string(m.dip_points) +
           " points)\n";
  }
  s += "\ngyro: ";
  if (r.gyro_ok) {
    s += "ok - bias " + vec(r.gyro_bias_rad_s, "%.5f") + " rad/s = " +
         vec(calib::V3{{r.gyro_bias_rad_s[0] * 57.29578f, r.gyro_bias_rad_s[1] * 57.29578f,
                        r.gyro_bias_rad_s[2] * 57.29578f}},
             "%.3f") +
         " deg/s, median of " + std::to_string(r.gyro_still_windows) + " still windows of " +
         std::to_string(r.gyro_windows) + "\n";
  } else {
    s += "REFUSED - no still window among " + std::to_string(r.gyro_windows) + " (most common reason: " +
         calib::to_string(r.gyro_typical_refusal) + ")\n";
  }
  const calib::AccResult& a = r.acc;
  char aline[120];
  calib::describe(a, aline, sizeof aline);
  s += "\naccelerometer: " + std::string(a.ok() ? "ok" : "REFUSED") + " - " + aline + ", " +
       std::to_string(a.poses) + " poses\n";
  if (a.ok()) {
    s += "  offset o        " + vec(a.offset_m_s2) + " m/s^2\n";
    s += "  scale k         " + vec(a.scale, "%.5f") + "\n";
    s += "  |a| - g         " + fmt("%.4f", static_cast<double>(a.residual_before_m_s2)) + " m/s^2 RMS before, " +
         fmt("%.4f", static_cast<double>(a.residual_after_m_s2)) + " after\n";
  }
  return s;
}

}  // namespace marg_calibrate
