// marg-calibrate's work: the node's own calibration code (firmware/calib) run over a
// recording, and the report. What it computes from what the recording allows: the
// magnetometer fit always; the gyro bias from still windows; the accelerometer where six poses
// are present.
#pragma once

#include <string>
#include <vector>

#include "calib/acc.hpp"
#include "calib/gyro.hpp"
#include "calib/mag.hpp"
#include "calib/mounting.hpp"
#include "marg_host/recording.hpp"

namespace marg_calibrate {

struct Options {
  calib::MagSettings mag;
  calib::GyroSettings gyro;
  calib::AccSettings acc;
  calib::Mounting imu_mount, mag_mount;  ///< applied to the recording's values first
};

struct Report {
  std::string source;
  std::size_t rows = 0, mag_samples = 0;
  calib::MagSettings mag_settings;
  calib::MagResult mag;
  // gyro: one GyroCalibrator per consecutive window; the bias is the per-axis median of the
  // windows that passed
  bool gyro_ok = false;
  calib::V3 gyro_bias_rad_s;
  int gyro_windows = 0, gyro_still_windows = 0;
  calib::GyroRefusal gyro_typical_refusal = calib::GyroRefusal::Collecting;  ///< most frequent
  calib::AccResult acc;
  std::vector<calib::AccPose> acc_poses;
  calib::Mounting imu_mount, mag_mount;
};

[[nodiscard]] Report calibrate(const marg_host::Recording& rec, const Options& opt);
/// The human-readable report (parameters, coverage, residual and norm spread before/after,
/// refusals with reasons).
[[nodiscard]] std::string text_report(const Report& r);

}  // namespace marg_calibrate
