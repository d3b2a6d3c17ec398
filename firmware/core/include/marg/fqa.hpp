// FQA: the factored quaternion algorithm (Yun, Bachmann & McGhee, "A simplified quaternion-based
// algorithm for orientation estimation from earth gravity and magnetic field measurements",
// IEEE TIM 57(3):638–650, 2008), a comparison row of the AGOF paper's Table I, as a float core.
//
// Orientation from one accelerometer/magnetometer pair, no gyro, no memory:
//   q = q_a ⊗ q_e ⊗ q_r
//   elevation q_e (about y):  sin θ = −â_x, cos θ = √(â_y² + â_z²)
//   roll      q_r (about x):  sin φ = â_y / cos θ, cos φ = â_z / cos θ
//   azimuth   q_a (about z):  m_l = q_e ⊗ q_r ⊗ m ⊗ q_r* ⊗ q_e* (the field in the level frame),
//                             [cos ψ, sin ψ] = [m_lx, −m_ly] / |m_l,xy|
// each factor built from the half-angle identities cos(α/2) = √((1+cos α)/2) and
// sin(α/2) = sin α / (2 cos(α/2)) (or the mirrored pair when cos α < 0), so no trigonometric
// function is evaluated (the paper's point) and the small-angle case loses no precision.
// The paper writes this in NED with an accelerometer reading −g along its z; here the same
// factors are written directly in our NWU convention (x north, z up, +g up at rest), so the
// output is sensor → NWU like every other core, and the reference north is the x axis.
// Singularity: at θ = ±90° the roll is undefined (cos θ = 0). The paper's remedy, as we read
// it: express the measurements in a sensor frame turned by a fixed offset rotation, solve there
// and turn the result back. Here the offset is 90° about sensor y (sensor x goes to −z), used
// within the margin below of ±90°: q = q' ⊗ q_off.
// Platform-free: no I/O, no heap, no exceptions; fixed-size Eigen types only.
#pragma once

#include <cstdint>

#include "marg/conventions.hpp"
#include "marg/plausibility.hpp"
#include "marg/sample.hpp"

namespace marg {

struct FqaSettings {
  /// The offset frame is used while |θ| > 90° − this margin, rad.
  float singularity_margin_rad = 0.1745329f;  // 10°
  /// Use a magnetometer value that was not refreshed since the last sample (FQA has no memory,
  /// so the last value is as good as the orientation it gave the sample before).
  bool use_stale_mag = true;
  float max_dt_s = 0.1f;  ///< Δt checks as in every core (FQA itself does not integrate)
  /// Plausibility bounds per axis, the AGOF core's (marg/plausibility.hpp): a channel beyond
  /// them is screened out before anything else (counted in counters().implausible); ≤ 0 = none.
  float max_gyro_rad_s = kPlausibleGyroRadS;
  float max_acc_m_s2 = kPlausibleAccMs2;
  float max_mag_uT = kPlausibleMagUt;

  /// Yun et al. 2008 as published (the only parameter is the singularity margin, which the
  /// paper leaves open).
  [[nodiscard]] static FqaSettings paper();
};

struct FqaDiagnostics {
  UpdateStatus status = UpdateStatus::WaitingForInit;
  std::uint16_t flags = 0;     ///< marg::flag bits
  bool offset_frame = false;   ///< the singularity-avoiding offset frame was used
};

struct FqaCounters {
  std::uint32_t samples = 0;
  std::uint32_t advanced = 0;
  std::uint32_t waiting_for_init = 0;
  std::uint32_t bad_time = 0;
  std::uint32_t held = 0;          ///< acc or mag unusable: previous orientation kept
  std::uint32_t offset_frame = 0;  ///< solved in the offset frame
  ImplausibleCounters implausible{};  ///< channels beyond PlausibleBounds (flag kImplausible)
};

class Fqa {
 public:
  explicit Fqa(const FqaSettings& settings = FqaSettings::paper());

  void reset();

  /// The gyro is not used: a non-finite gyro is not an error for this core. When the
  /// accelerometer or magnetometer is unusable the previous orientation is held (flags say
  /// which); the time stamp checks (BadTime, re-anchor) are those of every core.
  [[nodiscard]] UpdateStatus update(const MargSample& s);

  [[nodiscard]] const Quat& orientation() const { return q_; }
  [[nodiscard]] bool initialised() const { return initialised_; }
  [[nodiscard]] const FqaDiagnostics& diagnostics() const { return diag_; }
  [[nodiscard]] const FqaCounters& counters() const { return counters_; }
  [[nodiscard]] const FqaSettings& settings() const { return settings_; }

  /// The algorithm itself, stateless: false (q untouched) when a vector is zero/non-finite or
  /// the field is (nearly) vertical, so heading is undefined. `used_offset` reports the
  /// singularity branch.
  [[nodiscard]] static bool solve(const Vec3& acc, const Vec3& mag, float singularity_margin_rad,
                                  Quat& q, bool* used_offset = nullptr);

 private:
  FqaSettings settings_;
  Quat q_ = quat_identity<float>();
  std::int64_t last_t_us_ = 0;
  bool have_time_ = false;
  bool initialised_ = false;
  FqaDiagnostics diag_{};
  FqaCounters counters_{};
};

}  // namespace marg
