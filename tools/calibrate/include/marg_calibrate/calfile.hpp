// The calibration JSON file (schema: docs/calibration.md), and applying it to a recording
// before the filters run (marg-eval --calibration). One model, stated once:
//   m_cal = S · (R_mag m_raw − h)      a_cal = diag(k) · (R_imu a_raw − o)      ω_cal = R_imu ω_raw − b
// A part whose status is not "ok" is not applied (and says why in the file).
#pragma once

#include <string>

#include "marg_calibrate/calibrate.hpp"
#include "marg_host/recording.hpp"

namespace marg_calibrate {

struct CalFile {
  bool has_mag = false, has_gyro = false, has_acc = false;
  double hard_iron_uT[3] = {0, 0, 0};
  double soft_iron[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  double gyro_bias_rad_s[3] = {0, 0, 0};
  double acc_offset_m_s2[3] = {0, 0, 0};
  double acc_scale[3] = {1, 1, 1};
  double imu_mount[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  double mag_mount[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};

  [[nodiscard]] marg_host::Vec3d mag(const marg_host::Vec3d& m) const;
  [[nodiscard]] marg_host::Vec3d acc(const marg_host::Vec3d& a) const;
  [[nodiscard]] marg_host::Vec3d gyro(const marg_host::Vec3d& w) const;
  /// Applies every part to every row.
  void apply(marg_host::Recording& rec) const;
};

/// The JSON text of a report.
[[nodiscard]] std::string to_json(const Report& r);
/// The usable parts of a report as a CalFile.
[[nodiscard]] CalFile to_calfile(const Report& r);
/// Reads a calibration file; false with "FILE: what" in err (parse errors with the byte offset).
[[nodiscard]] bool read_calfile(const std::string& path, CalFile& out, std::string& err);

}  // namespace marg_calibrate
