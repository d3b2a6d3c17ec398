// Accelerometer offset and scale per axis from six or more static poses:
//   a_cal = diag(k) · (a_raw − o),   fitted so that |a_cal| = g in every pose.
// Poses are found in the stream: blocks of pose_s seconds in which the accelerometer and the
// gyro are still (their std below a bound) and |a| is near g. Each block is checked on its
// own (PoseCheck says why a block was not taken); a pose within min_separation of a kept one
// replaces it only when it is quieter. The fit needs each of the six faces (±x, ±y, ±z up)
// and is a Gauss-Newton solve of the 6 parameters (double, 6×6).
// Memory: at most kMaxPoses means (sizeof ≈ 400 B).
#pragma once

#include <cstdint>

#include "calib/linalg.hpp"
#include "calib/vec.hpp"

namespace calib {

enum class PoseCheck : std::uint8_t {
  Collecting = 0,  ///< block not complete
  Accepted,        ///< a new pose
  Replaced,        ///< a quieter capture of a pose already held
  Duplicate,       ///< same pose as one held, not quieter: ignored
  Moving,          ///< accelerometer or gyro std too high
  NotGravity,      ///< |a| too far from g
  Full,            ///< kMaxPoses held and this one is new: ignored
  BadSamples,      ///< non-finite values in the block
};
[[nodiscard]] const char* to_string(PoseCheck c);

enum class AccRefusal : std::uint8_t {
  None = 0,
  TooFewPoses,
  FacesMissing,    ///< a face (±x/±y/±z up) has no pose: offset and scale unobservable
  IllConditioned,
  Implausible,     ///< an offset or scale outside the settings' bounds
  ResidualTooLarge,
};
[[nodiscard]] const char* to_string(AccRefusal r);

struct AccSettings {
  float pose_s = 1.0f;
  float max_acc_std_m_s2 = 0.05f;
  float max_gyro_std_rad_s = 0.02f;
  float g_m_s2 = 9.80665f;
  float g_tolerance_m_s2 = 1.0f;
  float min_separation_rad = 0.5236f;  ///< 30°
  float face_cone_rad = 0.6109f;       ///< a pose counts for a face within 35° of it
  float max_offset_m_s2 = 2.0f;
  float min_scale = 0.9f, max_scale = 1.1f;
  float max_residual_m_s2 = 0.05f;     ///< RMS of |a_cal| − g over the poses
};

struct AccPose {
  V3 mean_m_s2;
  float std_m_s2 = 0.0f;  ///< largest per-axis std in the block
  std::uint32_t samples = 0;
};

struct AccResult {
  AccRefusal refusal = AccRefusal::TooFewPoses;
  V3 offset_m_s2;
  V3 scale = {{1.0f, 1.0f, 1.0f}};
  std::uint32_t missing = 0;        ///< Direction mask: faces with no pose (direction up)
  float residual_before_m_s2 = 0.0f;///< RMS(|a_raw| − g)
  float residual_after_m_s2 = 0.0f; ///< RMS(|a_cal| − g)
  int poses = 0;
  [[nodiscard]] bool ok() const { return refusal == AccRefusal::None; }
};

std::uint32_t describe(const AccResult& r, char* buf, std::uint32_t n);

/// The fit's temporaries and its state, kept off the stack (see MagFitWork). No
/// initialisation needed.
struct AccFitWork {
  double n[21];      ///< Gauss-Newton normal matrix, packed lower triangle (factored in place)
  double t[6][6];    ///< the eigenvalue (condition) scratch
  // The resumable fit's state (AccCalibrator::fit_begin / fit_step).
  AccResult r;       ///< the result, complete once fit_step() returned true
  double o[3], k[3], b[6], step[6], se;
  detail::JacobiState jac;
  detail::CholeskyState<6> chol;
  std::uint32_t faces;
  std::uint8_t stage, it, q;
};

class AccCalibrator {
 public:
  static constexpr int kMaxPoses = 12;
  explicit AccCalibrator(const AccSettings& s = {}) : s_(s) { reset(); }
  void reset();
  /// One sample; returns what happened to the block it completed (Collecting otherwise).
  PoseCheck add(std::uint64_t t_us, const V3& acc_m_s2, const V3& gyr_rad_s);
  [[nodiscard]] int poses() const { return n_poses_; }
  [[nodiscard]] const AccPose& pose(int i) const { return poses_[i]; }
  /// Direction mask of faces (direction pointing up) held by some pose.
  [[nodiscard]] std::uint32_t faces() const;
  [[nodiscard]] PoseCheck last_check() const { return last_; }
  /// The fit (Gauss-Newton); fit_begin() and fit_step() run to the end.
  [[nodiscard]] AccResult fit(AccFitWork& work) const;
  /// The same fit in slices, as MagCalibrator::fit_step (budget in the same units; the
  /// largest item kMaxFitItem); the result in work.r once fit_step() returned true.
  static constexpr std::uint32_t kMaxFitItem = 180;
  void fit_begin(AccFitWork& work) const;
  bool fit_step(AccFitWork& work, std::uint32_t budget) const;
  [[nodiscard]] AccResult fit() const {
    AccFitWork work;
    return fit(work);
  }
  [[nodiscard]] const AccSettings& settings() const { return s_; }

 private:
  PoseCheck close_block();
  std::uint32_t fit_item(AccFitWork& w) const;
  AccSettings s_;
  AccPose poses_[kMaxPoses];
  int n_poses_ = 0;
  PoseCheck last_ = PoseCheck::Collecting;
  // the open block
  std::uint64_t t0_ = 0;
  bool open_ = false, bad_ = false;
  V3 a0_, w0_;
  float sa_[3] = {}, saa_[3] = {}, sw_[3] = {}, sww_[3] = {};
  std::uint32_t n_ = 0;
};

}  // namespace calib
