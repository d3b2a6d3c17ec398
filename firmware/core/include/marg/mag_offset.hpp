// Online magnetometer hard-iron (offset) estimate from the gyro: the float core's in-run
// calibration for a magnet or steel part that moves with the sensor.
//
// Model: m = f + b, f the field as the sensor sees it (fixed in the earth, turning with the
// sensor), b a constant offset in the sensor frame. Over a stretch in which the gyro turns the
// sensor by P (sensor-frame vectors: f_now = P f_then), m_now − b = P (m_then − b), which is
// linear in b: (I − P) b = m_now − P m_then. Each stretch (a "pair" of fresh magnetometer
// samples at least min_angle apart) adds one such equation to normal equations with a
// forgetting time constant; the estimate is accepted only when they are well conditioned
// (rotation about at least two axes: the smallest eigenvalue of Σ(I − P)ᵀ(I − P)) and the
// pairs agree with it (RMS residual) and it is large enough to be an offset, and the offset in
// use moves toward it at a bounded rate.
// Unlike a sphere fit (firmware/calib/mag.hpp, which needs the directions covered and stores
// points), this needs no coverage and no stored points, and a field that is fixed in the earth
// (a stationary magnet, steel in the room) is consistent with b = 0, so it is not mistaken
// for an offset; a field that changes while the sensor turns fails the residual check.
// Fixed memory (about 30 floats), no heap; the per-sample cost is one quaternion step.
#pragma once

#include <cstdint>

#include "marg/conventions.hpp"

namespace marg {

struct MagOffsetSettings {
  float tau_s = 60.0f;            ///< forgetting time constant of the normal equations, s
  float min_angle_rad = 0.35f;    ///< rotation over a pair before it makes an equation (20°)
  float max_pair_s = 2.0f;        ///< a pair that has not turned that far by then is restarted
  float min_info = 1.0f;          ///< smallest eigenvalue of Σ(I − P)ᵀ(I − P) to accept (two 60° turns about perpendicular axes)
  float max_residual_uT = 2.5f;   ///< RMS residual of the pairs about the solution to accept
  float max_offset_uT = 1000.0f;  ///< a solution beyond this is not an offset (refused)
  /// A solution below this is not taken (held): on calibrated sensors without an offset the
  /// fit returns a few tenths of a µT of calibration residue, worth about 1° of heading at a
  /// horizontal field of 20 µT; an attached magnet's offset is tens of µT.
  float min_offset_uT = 5.0f;
  /// Once locked, a pair whose residual about the accepted solution exceeds
  /// misfit_factor × max_residual is a misfit; max_misfits in a row drop the equations
  /// gathered so far (the offset has changed); the offset in use is held until a new
  /// solution, or returns to zero if those pairs all fit no offset.
  float misfit_factor = 3.0f;
  std::uint32_t max_misfits = 5;
  float max_rate_uT_s = 10.0f;    ///< the offset in use moves toward the solution at most this fast
};

struct MagOffsetCounters {
  std::uint32_t pairs = 0;            ///< equations added
  std::uint32_t pairs_dropped = 0;    ///< stretches restarted: too slow, gyro gap, bad magnetometer
  std::uint32_t solves = 0;           ///< solutions attempted (one per pair)
  std::uint32_t ill_conditioned = 0;  ///< refused: too little rotation about some axis
  std::uint32_t inconsistent = 0;     ///< refused: residual above max_residual, or beyond max_offset
  std::uint32_t below_min = 0;        ///< solution below min_offset: taken as no offset
  std::uint32_t restarts = 0;         ///< equations dropped after max_misfits misfits in a row
  std::uint32_t accepted = 0;         ///< solutions the offset in use moves toward
};

class MagOffset {
 public:
  explicit MagOffset(const MagOffsetSettings& s = MagOffsetSettings{})
      : s_(s), cos2_half_min_(cos_sq_half(s.min_angle_rad)) {
    reset();
  }
  void reset();
  /// One sample: w the bias-corrected gyro (rad/s, sensor frame), dt the step since the
  /// previous sample (s; ≤ 0 or non-finite = gap: the stretch is restarted), mag the raw
  /// magnetometer (µT) and whether it is a fresh, plausible reading (else only the gyro is used).
  void update(const Vec3& w, float dt, const Vec3& mag, bool mag_usable);
  /// The offset in use (µT, sensor frame): subtract it from the magnetometer. Zero until accepted.
  [[nodiscard]] const Vec3& offset() const { return offset_; }
  /// The latest accepted solution (the offset in use moves toward it).
  [[nodiscard]] const Vec3& solution() const { return solution_; }
  [[nodiscard]] bool locked() const { return locked_; }
  [[nodiscard]] float min_info() const { return last_info_; }
  [[nodiscard]] float residual_uT() const { return last_residual_; }
  [[nodiscard]] const MagOffsetCounters& counters() const { return counters_; }
  /// Counts the steps that may have changed offset() (reset() included), so that a caller can
  /// keep a function of the offset until it changes (it wraps around: compare for equality).
  [[nodiscard]] std::uint32_t changes() const { return changes_; }

 private:
  void restart(const Vec3& mag, bool usable);
  void add_pair(const Vec3& mag);

  static float cos_sq_half(float angle_rad);

  MagOffsetSettings s_;
  float cos2_half_min_;  ///< cos²(min_angle/2), from the settings once
  Quat q_rel_ = quat_identity<float>();  ///< current sensor frame → the pair's first frame (not normalised)
  Vec3 m_then_ = Vec3::Zero();
  bool have_then_ = false;
  float pair_t_ = 0.0f;       ///< time since the pair's first sample, s
  float since_pair_ = 0.0f;   ///< time since the last equation (for the forgetting factor), s
  Mat3 h_ = Mat3::Zero();     ///< Σ Aᵀ A
  Vec3 r_ = Vec3::Zero();     ///< Σ Aᵀ y
  float yy_ = 0.0f;           ///< Σ |y|²
  float n_ = 0.0f;            ///< Σ weights (equations)
  std::uint32_t misfits_ = 0;  ///< misfit pairs in a row
  std::uint32_t zero_fits_ = 0;  ///< of those, the ones that fit no offset
  Vec3 solution_ = Vec3::Zero();
  Vec3 offset_ = Vec3::Zero();
  bool locked_ = false;
  float last_info_ = 0.0f, last_residual_ = 0.0f;
  MagOffsetCounters counters_{};
  std::uint32_t changes_ = 0;
};

}  // namespace marg
