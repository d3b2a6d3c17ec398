// The Adaptive-Gain Orientation Filter (Tian & Tan), float core, as ../shared/spec/agof.md
// reads it: one Gauss–Newton direction per sample from (JᵀJ + q qᵀ), fused with the gyro by
// either the simplified form (eq. 9) or the adaptive weights (eq. 6–8), gyro bias drift
// compensation (eq. 10) and adaptive measurement / reference vectors (§II-D.2).
// Platform-free: no I/O, no heap, no exceptions; fixed-size Eigen types only.
#pragma once

#include <cstdint>

#include "marg/conventions.hpp"
#include "marg/mag_offset.hpp"
#include "marg/plausibility.hpp"
#include "marg/sample.hpp"

namespace marg {

enum class FusionForm : std::uint8_t {
  Simplified,       ///< eq. 9: q̇ = q̇_ω − β q̇_ε, Euler step, normalise
  AdaptiveWeights,  ///< eq. 6–8: k q_a + (1−k) q_ω with λ = α|q̇_ω|Δt, k = β/(λ/Δt + β)
};

struct AgofSettings {
  FusionForm fusion = FusionForm::Simplified;
  float beta = 0.0756f;   ///< gain on the normalised GN direction, 1/s (quaternion rate)
  /// λ augmentation, adaptive form only (paper: α > 1, value not given). Chosen on BROAD:
  /// the error falls monotonically with α, since for small α the weight k discounts the
  /// gyro's own motion; as α grows the form tends to the simplified one (the sweep's figures:
  /// docs/agof-tuning.md).
  float alpha = 100.0f;
  float zeta = 0.003f;    ///< gyro bias drift gain, 1/s
  /// Remove the component of Δq along q before normalising (extension, off in the paper).
  /// With the "½ − x² − y²" forms, (Jq)ᵀε ≠ 0 away from identity, so part of the paper's
  /// normalised step is radial and lost in the normalisation: the effective gain then depends
  /// on the orientation itself (at 90° from identity it drops to about a third). The tangent
  /// part is the rotation the step asks for; normalising it makes β the rate everywhere.
  bool tangent_step = false;
  /// The paper normalises the GN step (q̇_ε = Δq/|Δq|), so the correction runs at rate β
  /// whatever the error's size, like a sign function: at rest, noise alone makes it chatter
  /// at full rate. Off (extension): q̇_ε = Δq, the GN estimate of the error itself, which
  /// turns β into 1/τ of a first-order complementary filter and ζ into an integral gain.
  bool normalise_step = true;
  /// Weight of the magnetometer rows against the accelerometer rows in the GN system
  /// (weighted least squares, JᵀWJ); 1 in the paper. Below 1 the field's dip pulls less on
  /// the inclination.
  float mag_weight = 1.0f;
  /// Low-pass the accelerometer and magnetometer in a gyro-only (strapdown) frame before
  /// they enter the GN step, time constants in s; 0 = raw (paper). During the start-up phase
  /// a short time constant (0.3 s) is used instead, so a poor first sample is forgotten
  /// within the phase while the accelerations of someone already moving are still smoothed. Linear accelerations of
  /// human movement average out over a second or two while gravity stays (the idea of VQF's
  /// inertial-frame filtering, Laidig & Seel 2023), so the accelerometer need not be gated.
  float acc_lp_tau_s = 0.0f;
  float mag_lp_tau_s = 0.0f;
  /// Rest detection for the gyro bias (extension; VQF's idea): when, for rest_time_s, the
  /// gyro stays within rest_gyro_rad_s of its low-pass, the low-passed gyro is below
  /// rest_max_rate_rad_s (the largest bias believed possible: a slow steady turn above it is
  /// never taken for bias), and the accelerometer within rest_acc_m_s2 of its low-pass, the
  /// bias follows the low-passed gyro with time constant rest_bias_tau_s. 0 = off. ζ then
  /// only needs to track slow drift in motion.
  float rest_gyro_rad_s = 0.0f;
  float rest_max_rate_rad_s = 0.035f;
  float rest_acc_m_s2 = 0.5f;
  float rest_time_s = 1.5f;
  float rest_bias_tau_s = 2.0f;

  // Adaptive measurement vectors. A gate ≤ 0 switches that gate off.
  float gravity_m_s2 = 0.0f;   ///< |g|; 0 = take the norm of the initialising accelerometer
  float acc_gate_m_s2 = 0.25f; ///< ε_a: accelerometer used while ||a|−|g|| ≤ ε_a
  float mag_gate_uT = 2.0f;    ///< ε_m: magnetometer used while ||m|−|m₀|| ≤ ε_m
  float mag_dip_gate_rad = 0.0f;  ///< also reject when the dip angle leaves its reference by more
  float max_reject_s = 0.0f;   ///< a sensor rejected this long is re-admitted (mag: its
                               ///< reference re-learned); 0 = never (paper)
  bool use_stale_mag = false;  ///< use a magnetometer value that has not been refreshed

  // Start-up: a larger gain with the gates open for the first seconds (as x-io Fusion does).
  float startup_s = 0.0f;
  float startup_beta = 0.5f;

  // Limits on the inputs and the state.
  float max_dt_s = 0.1f;          ///< a larger Δt is not integrated (the clock is re-anchored)
  float gyro_range_rad_s = 0.0f;  ///< full scale per axis, 0 = unknown (no saturation check)
  float acc_range_m_s2 = 0.0f;
  float mag_range_uT = 0.0f;
  float max_bias_rad_s = 0.2f;    ///< the bias estimate is clamped to this per axis
  /// Plausibility bounds per axis: a reading beyond them cannot be a measurement (a chip
  /// cannot report more than its full scale; 75 rad/s ≈ 4300 °/s, 400 m/s² ≈ 41 g, 5000 µT
  /// ≈ the AK09916's full scale). Such a sample never reaches any state (low-passes, rest
  /// detector, bias, field reference): an implausible gyro skips the sample (BadGyro), an
  /// implausible accelerometer or magnetometer is rejected as invalid. Flagged kImplausible
  /// and counted per channel. Where a range (full scale) is set, the bound is at most 1.25×
  /// it (room for calibration gains). ≤ 0 = no bound. The same bounds and rule as the
  /// baselines' gate (marg/plausibility.hpp).
  float max_gyro_rad_s = kPlausibleGyroRadS;
  float max_acc_m_s2 = kPlausibleAccMs2;
  float max_mag_uT = kPlausibleMagUt;

  /// Fast re-convergence (extension): when the predicted gravity and the (low-passed)
  /// accelerometer, or the predicted and the measured (gated-in) field's heading, disagree by
  /// more than recover_angle_rad for recover_time_s, the start-up phase is run again (its
  /// gain, its short low-pass, open gates): a gyro beyond its range, a saturated or
  /// mis-stamped stretch leaves the filter far off, and β alone would take minutes. 0 = off.
  float recover_angle_rad = 0.0f;
  float recover_time_s = 1.0f;

  /// IMU-only (6D) operation. use_mag = false: the magnetometer is never used (initialised
  /// from the accelerometer alone, heading gyro-only, kImuOnly on every update). With
  /// use_mag, imu_after_s > 0: no usable magnetometer for this long before initialisation
  /// initialises from the accelerometer alone (heading 0), and without a usable field for
  /// this long later kImuOnly is flagged. A field that appears after an accelerometer-only
  /// start becomes the reference (magnetic north); the heading then converges at the
  /// correction rate (with recovery on, at the start-up rate), never by a jump.
  bool use_mag = true;
  float imu_after_s = 0.0f;

  /// Robust field reference (extension). During the start-up phase |m₀| and the earth-frame
  /// reference are averaged over the accepted samples rather than taken from the first one.
  /// A field rejected for max_reject_s becomes the new reference only if it has also been
  /// self-consistent (norm within half the gate, vertical component of the unit field in
  /// earth frame within field_dip_tol) for field_consistent_s; 0 = re-learn regardless
  /// (older behaviour). The field first learned is remembered: a field that matches it again
  /// (norm within the gate, dip within the tolerance) restores it at once.
  bool field_window = false;
  float field_consistent_s = 0.0f;
  float field_dip_tol_rad = 0.035f;

  /// Gain on the heading part of the correction (the component of the GN step about the
  /// predicted vertical), 1/s; ≤ 0 = β (paper). A heading gain above the inclination gain lets
  /// the magnetometer keep up with phone-grade gyro bias while the accelerometer, whose
  /// errors in motion are larger, keeps its small β.
  float heading_beta = 0.0f;
  /// Heading-only magnetometer (extension): the measured field's direction is replaced by the
  /// one with the reference's dip about the predicted vertical (its horizontal part kept), so
  /// the field rows correct heading only and inclination comes from the accelerometer alone
  /// (the field's dip, disturbed or stale, no longer tilts the estimate). Off in the paper.
  bool mag_heading_only = false;
  /// Online hard-iron estimate (extension, marg/mag_offset.hpp): a magnetometer offset that
  /// moves with the sensor (a magnet or steel part attached to it) estimated in-run from the
  /// gyro and subtracted before everything else; when the offset in use has moved by more
  /// than a quarter of the field gate (at least 1 µT) since the field reference was learned,
  /// the reference (|m₀| and its direction) is learned again from the current estimate.
  /// Float core only (to_fixed() refuses it: unsupported::kMagOffset).
  bool mag_offset = false;
  /// Heading correction at the magnetometer's own rate (extension): on a fresh field sample
  /// the heading part of the correction is applied over the time since the previous fresh
  /// sample (at most max_dt) instead of this sample's Δt, so a magnetometer slower than the
  /// gyro (a phone's 50 Hz beside 100–200 Hz) corrects heading by the same angle per second
  /// as one sampled with the gyro. Float core only (unsupported::kMagRateGain).
  bool mag_rate_gain = false;
  /// Gyro bias from the field's heading alone, 1/s² (0 = off): ω_b += ζ_h · 2(v·z) v · Δt_m,
  /// v the predicted vertical, z the Gauss–Newton step before it is normalised (half the
  /// error rotation), Δt_m the time since the previous fresh field sample; only on samples
  /// whose field is in use. An integral gain on the heading error: the field's heading is
  /// not moved by linear acceleration, which ζ (on the whole, normalised step) integrates in
  /// motion. Float core only (unsupported::kHeadingZeta).
  float heading_zeta = 0.0f;
  /// Catch-up after a magnetic disturbance (extension; VQF's rejection factor): the time T
  /// for which fresh field samples were rejected (at most 60 s) is remembered, and once the
  /// field is in use again the heading gain is this factor higher until T / factor has passed,
  /// so the heading the gyro drifted meanwhile is corrected sooner. ≤ 1 = off. Float core only
  /// (unsupported::kMagCatchup).
  float mag_catchup = 0.0f;
  /// Heading gain once the gyro bias has been measured at rest, 1/s (≤ 0 = off). Until the
  /// rest detector has held for 3 rest_bias_tau_s in all since initialisation (the rest
  /// estimate has converged to 5 %), the gyro's bias is unknown (a phone in the hand is never
  /// at rest) and the heading gain stays heading_beta (or β), high enough to hold heading
  /// against a bias of a few tenths of °/s. After such a rest the bias left is what the rest
  /// estimate missed, and this smaller gain lets the gyro carry heading through the field's
  /// local errors (VQF's bias covariance plays this part). Needs rest detection
  /// (rest_gyro_rad_s > 0). Float core only (unsupported::kRestedHeadingBeta).
  float rested_heading_beta = 0.0f;

  /// Tian & Tan's Table I values (β, ζ, ε_a, ε_m), simplified fusion, no extensions.
  [[nodiscard]] static AgofSettings paper();
  /// What the product ships: the output of tools/tune-agof (docs/agof-tuning.md).
  [[nodiscard]] static AgofSettings product_default();
  /// The product default for the fixed-point core (nodes without an FPU): settings that both
  /// cores implement (none of the float-only extensions; agof_default.cpp says which values and
  /// why). Its scores are the `agof-fixed` rows of docs/results.md.
  [[nodiscard]] static AgofSettings product_default_fixed();
};

struct AgofDiagnostics {
  UpdateStatus status = UpdateStatus::WaitingForInit;
  std::uint16_t flags = 0;      ///< marg::flag bits
  float dt_s = 0.0f;            ///< Δt used (0 when not integrated)
  float gain = 0.0f;            ///< correction rate applied: β, or k·λ/Δt in the adaptive form
  float acc_norm_error = 0.0f;  ///< |a| − |g|, m/s²
  float mag_norm_error = 0.0f;  ///< |m| − |m₀|, µT
  float dip_error_rad = 0.0f;   ///< dip angle of (a, m) minus the reference dip (0 with the dip gate off)
  Vec3 gyro_bias = Vec3::Zero();  ///< rad/s, after this update
};

/// Totals since reset: nothing the core drops goes uncounted.
struct AgofCounters {
  std::uint32_t samples = 0;
  std::uint32_t advanced = 0;
  std::uint32_t waiting_for_init = 0;
  std::uint32_t bad_time = 0;
  std::uint32_t bad_gyro = 0;
  std::uint32_t acc_rejected = 0;
  std::uint32_t mag_rejected = 0;
  std::uint32_t solve_failed = 0;
  std::uint32_t reject_timeouts = 0;
  std::uint32_t gyro_implausible = 0;  ///< samples skipped: gyro beyond max_gyro
  std::uint32_t acc_implausible = 0;   ///< accelerometer beyond max_acc: rejected
  std::uint32_t mag_implausible = 0;   ///< magnetometer beyond max_mag: rejected
  std::uint32_t recoveries = 0;        ///< start-up phase re-entered after a disagreement
  std::uint32_t imu_only = 0;          ///< updates without a field reference in use (kImuOnly)
};

class Agof {
 public:
  explicit Agof(const AgofSettings& settings = AgofSettings::product_default());

  /// Back to the uninitialised state (the next valid acc/mag pair initialises).
  void reset();
  /// Start from a stored gyro bias (rad/s) instead of zero; call after reset().
  void set_gyro_bias(const Vec3& bias_rad_s);

  [[nodiscard]] UpdateStatus update(const MargSample& s);

  [[nodiscard]] const Quat& orientation() const { return q_; }
  [[nodiscard]] bool initialised() const { return initialised_; }
  [[nodiscard]] const AgofDiagnostics& diagnostics() const { return diag_; }
  [[nodiscard]] const AgofCounters& counters() const { return counters_; }
  [[nodiscard]] const AgofSettings& settings() const { return settings_; }
  [[nodiscard]] const Vec3& mag_reference() const { return b_ref_; }
  /// The online hard-iron estimate (mag_offset): its offset() is what the core subtracts.
  [[nodiscard]] const MagOffset& mag_offset() const { return mag_off_; }

  /// h(q, d) = R(q)ᵀ d and its analytic Jacobian ∂h/∂q (3×4), written from the
  /// "½ − x² − y²" forms as the paper does (so they are exact for the non-unit q too). The
  /// update needs only predict(); jacobian() is the spec's form that gn_direction() is
  /// derived from and tested against.
  static Vec3 predict(const Quat& q, const Vec3& d);
  static Eigen::Matrix<float, 3, 4> jacobian(const Quat& q, const Vec3& d);
  /// The Gauss–Newton direction Δq = (JᵀJ + q qᵀ)⁻¹ Jᵀ ε of spec step 4, for unit q, from the
  /// predictions h = predict(q, d), residuals ε = h − measurement and earth references d of
  /// the gravity and field rows (field rows weighted by w_b): z with Δq = q ⊗ z. Solved in
  /// the basis [q, q⊗e_x, q⊗e_y, q⊗e_z], where the 4×4 system reduces to a 3×3 one (the
  /// derivation is in agof.cpp; tests compare it with the 4×4 solve). False when the system
  /// is not positive definite (the 4×4 factorisation would fail).
  static bool gn_direction(const Vec3& h_g, const Vec3& e_g, const Vec3& d_g, const Vec3& h_b,
                           const Vec3& e_b, const Vec3& d_b, float w_b, Quat& z);

 private:
  bool try_initialise(const MargSample& s, bool acc_ok, bool mag_ok);
  void learn_field(const Vec3& m, const Vec3& acc_unit);
  /// The offset in use has moved from the one the field reference was learned with (by more
  /// than max(1, mag_gate/4) µT).
  bool offset_moved();
  /// 0 valid, 1 invalid (non-finite, zero, at full scale), 2 implausible (beyond the limit);
  /// range and limit as the bits of |value| (agof.cpp: limit_bits()).
  std::uint16_t check_vector(const Vec3& v, std::uint32_t range, std::uint32_t limit, std::uint32_t& implausible);

  AgofSettings settings_;
  Quat q_ = quat_identity<float>();
  Vec3 acc_lp_ = Vec3::Zero();  ///< low-passed accelerometer (strapdown-frame filter), sensor frame
  Vec3 mag_lp_ = Vec3::Zero();  ///< low-passed magnetometer (strapdown-frame filter), sensor frame
  Vec3 rest_gyr_lp_ = Vec3::Zero();        ///< rest detector: low-passed gyro, sensor frame
  Vec3 rest_acc_lp_ = Vec3::Zero();        ///< rest detector: low-passed accelerometer
  // Durations are counted in whole µs from the time stamps (a float sum of Δt drifts off an
  // exact multiple of Δt and would move a decision by one sample).
  std::int64_t rest_us_ = 0;               ///< how long the rest conditions have held
  Vec3 bias_ = Vec3::Zero();
  Vec3 b_ref_ = Vec3(1.0f, 0.0f, 0.0f);  ///< earth-frame unit field reference
  Vec3 m_prev_ = Vec3(1.0f, 0.0f, 0.0f); ///< last magnetometer measurement vector used
  float g_norm_ = 9.81f;
  float m0_norm_ = 50.0f;
  float dip_ref_ = 0.0f;
  std::int64_t acc_reject_us_ = 0;
  std::int64_t mag_reject_us_ = 0;
  std::int64_t since_init_us_ = 0;
  std::int64_t startup_us_ = 0;     ///< settings in µs, converted once at construction
  std::int64_t max_reject_us_ = 0;
  std::int64_t rest_time_us_ = 0;
  std::int64_t max_dt_us_ = 0;
  std::int64_t recover_us_ = 0;     ///< how long the disagreement has lasted
  float recover_cos_ = 1.0f;
  float recover_fine_cos_ = 1.0f;   ///< a quarter of the angle: the recovery phase lasts while above
  std::int64_t recover_total_us_ = 0;
  std::int64_t recover_time_us_ = 0;
  std::int64_t imu_after_us_ = 0;
  std::int64_t field_consistent_us_ = 0;
  std::int64_t wait_start_us_ = 0;  ///< first usable accelerometer while waiting for a field
  bool waiting_ = false;
  bool recovering_ = false;         ///< the start-up phase in force is a recovery
  bool win_active_ = false;         ///< start-up field averaging under way
  bool ref_home_ = true;            ///< b_ref_ is the field first learned
  bool have_field_ = false;         ///< b_ref_ / m0 hold a learned field (false: 6D)
  // Start-up averages of the field (field_window): Σ|m|, Σ â·m̂ (the vertical part), count.
  float win_norm_ = 0.0f, win_v_ = 0.0f;
  std::uint32_t win_n_ = 0;
  // The field first learned (restored when it returns) and the candidate for re-learning.
  Vec3 home_b_ = Vec3(1.0f, 0.0f, 0.0f);
  float home_norm_ = 0.0f;
  float cand_norm_ = 0.0f, cand_v_ = 0.0f;
  std::int64_t cand_us_ = 0;
  MagOffset mag_off_;
  Vec3 ref_offset_ = Vec3::Zero();  ///< the offset in use when the field reference was learned
  // offset_moved()'s last answer, valid while moved_known_ and mag_off_.changes() is as then
  // (ref_offset_'s assignments clear moved_known_).
  bool moved_known_ = false, moved_ = false;
  std::uint32_t moved_changes_ = 0;
  std::int64_t since_fresh_us_ = 0;  ///< time since the previous fresh field sample (at most max_dt)
  std::int64_t catchup_us_ = 0;      ///< rejection time still to catch up (mag_catchup)
  bool rested_ = false;              ///< the bias has been measured at rest since initialisation
  std::int64_t rest_total_us_ = 0;   ///< time at rest until rested_
  std::int64_t rested_us_ = 0;       ///< 3 rest_bias_tau_s: the rest estimate has converged
  // plausible_limit() and the full scale of each channel, from the settings once, as the IEEE
  // bits of the value (or all ones: none) that update() compares |v_i|'s bits with.
  std::uint32_t gyro_limit_ = 0, acc_limit_ = 0, mag_limit_ = 0;
  std::uint32_t gyro_range_ = 0, acc_range_ = 0, mag_range_ = 0;
  SampleClock clock_;
  bool initialised_ = false;
  AgofDiagnostics diag_{};
  AgofCounters counters_{};
};

}  // namespace marg
