// KF: a quaternion Kalman filter for the AGOF paper's Table I comparison row, as a standard
// multiplicative EKF (error-state, "MEKF"), float core.
//
// Model
//   State: q (sensor → NWU earth, conventions.hpp) and gyro bias b (rad/s, sensor frame).
//   Error state x = [δθ, δb] (6): q_true = q ⊗ [1, δθ/2] (δθ in the sensor frame), b_true = b + δb.
//   Prediction (gyro), ω_c = ω − b:
//     q ← q ⊗ exp(½ ω_c Δt)   (exact for a rate constant over Δt)
//     Φ = [[I − [ω_c Δt]×, −I Δt], [0, I]],  Q = diag((σ_g² + (k_s |ω_c|)²·T) Δt I, σ_b² Δt I)
//     The optional (k_s |ω_c|)² term stands for the gyro's scale-factor and cross-axis
//     errors, which grow with the rate and are not white: modelled as white noise over a
//     correlation time T = 1 s. Off by default: on the BROAD trials any k_s ≥ 0.002 made the
//     filter trust the (motion-corrupted) accelerometer more during fast motion and doubled
//     its error.
//     P ← Φ P Φᵀ + Q
//   Accelerometer update (gravity direction): z = a/|a|, ẑ = R(q)ᵀ e_z, H = [[ẑ]×, 0],
//     R_a = (σ_a,eff / |a|)² I with σ_a,eff = σ_a + k_a·| |a| − g |: the accelerometer's noise
//     is inflated by how far its norm is from g, so during linear acceleration it is trusted
//     less (this inflation is the only motion handling; there is no hard gate).
//   Magnetometer update (heading only, horizontal reference): m_E = R(q) m; the scalar
//     measurement is the earth-frame heading error ψ_e = −atan2(m_E,y, m_E,x) (the field's
//     horizontal part must point to +x, north), H = [ẑᵀ, 0] (the error rotation about the
//     vertical), σ_ψ = σ_m / |m_E,xy|. The gain's attitude rows are then projected onto the
//     sensor-frame vertical (K_θ ← ẑ ẑᵀ K_θ): a magnetometer update never tilts the estimate.
//     The bias rows are kept: through P's cross terms they may learn a bias off the vertical,
//     which the accelerometer updates keep in check (projecting them too made BROAD's mean
//     RMSE worse and slowed convergence).
//   Every update: Joseph form P ← (I − KH) P (I − KH)ᵀ + K R Kᵀ (valid for the projected gain
//   too), then P ← ½(P + Pᵀ) with its diagonal floored, so P stays symmetric positive.
//   After each update the error is moved into q and b and reset to zero (reset Jacobian ≈ I).
// Initialisation: q from marg::triad_nwu of the first valid accelerometer/magnetometer pair,
// b = 0, P = diag(σ_θ0² I, σ_b0² I); |g| measured from that sample unless configured.
// Platform-free: no I/O, no heap, no exceptions; fixed-size Eigen types only.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "marg/conventions.hpp"
#include "marg/plausibility.hpp"
#include "marg/sample.hpp"

namespace marg {

struct KfSettings {
  // Defaults: a consumer MEMS MARG chip of the MPU-9250 / ICM-20948 class at 100–300 Hz. The
  // gyro numbers are its data sheet's; the accelerometer and magnetometer σ are *effective*
  // values: the sensors' own noise (≈0.03 m/s², ≈0.5 µT, see datasheet()) is negligible next
  // to what the filter must treat as noise on a moving person (linear acceleration of a few
  // m/s², indoor field disturbances of a few µT). On the 16 BROAD trials these defaults do
  // better than datasheet() or a scale-factor state (k_s); the defaults' figures:
  // docs/results.md (`kf`).
  float gyro_noise_rad_s_sqrt_hz = 1.75e-4f;  ///< σ_g, gyro noise density (0.01 °/s/√Hz)
  float gyro_bias_rw_rad_s2_sqrt_hz = 3e-5f;  ///< σ_b, bias random walk, rad/s per √s
  float gyro_scale_error = 0.0f;  ///< k_s, scale-factor + cross-axis error, dimensionless
                                  ///< (data sheets: ±3 %, ±2 % uncalibrated); 0 = off
  float acc_noise_m_s2 = 2.0f;    ///< σ_a per axis, m/s² (effective, ≈0.2 g of motion)
  float acc_motion_gain = 1.0f;   ///< k_a: σ_a,eff = σ_a + k_a·||a| − g|, dimensionless
  float mag_noise_uT = 5.0f;      ///< σ_m per axis, µT (effective, indoor disturbance)
  float init_attitude_sigma_rad = 0.1f;  ///< σ_θ0 after TRIAD initialisation
  float init_bias_sigma_rad_s = 0.02f;   ///< σ_b0 (~1 °/s residual after calibration)
  float gravity_m_s2 = 0.0f;      ///< |g|; 0 = the norm of the initialising accelerometer
  bool use_stale_mag = false;     ///< fuse a magnetometer value that was not refreshed
  float max_dt_s = 0.1f;          ///< a larger Δt is not integrated (the clock is re-anchored)
  float max_bias_rad_s = 0.2f;    ///< the bias estimate is clamped to this per axis
  /// Plausibility bounds per axis, the AGOF core's (marg/plausibility.hpp): a channel beyond
  /// them is screened out before anything else (counted in counters().implausible); ≤ 0 = none.
  float max_gyro_rad_s = kPlausibleGyroRadS;
  float max_acc_m_s2 = kPlausibleAccMs2;
  float max_mag_uT = kPlausibleMagUt;

  /// The defaults above (effective measurement noise for human motion).
  [[nodiscard]] static KfSettings typical_mems();
  /// Pure data-sheet measurement noise (σ_a = 0.05 m/s², σ_m = 0.5 µT): optimal at rest,
  /// overconfident in its accelerometer during motion. Kept to show that sensitivity.
  [[nodiscard]] static KfSettings datasheet();
};

struct KfDiagnostics {
  UpdateStatus status = UpdateStatus::WaitingForInit;
  std::uint16_t flags = 0;   ///< marg::flag bits
  float dt_s = 0.0f;         ///< Δt used (0 when not integrated)
  float acc_sigma = 0.0f;    ///< σ of the unit gravity direction used this update (0: not fused)
  float heading_innovation_rad = 0.0f;  ///< ψ_e of the magnetometer update (0: not fused)
};

struct KfCounters {
  std::uint32_t samples = 0;
  std::uint32_t advanced = 0;
  std::uint32_t waiting_for_init = 0;
  std::uint32_t bad_time = 0;
  std::uint32_t bad_gyro = 0;
  std::uint32_t acc_rejected = 0;
  std::uint32_t mag_rejected = 0;
  std::uint32_t solve_failed = 0;
  ImplausibleCounters implausible{};  ///< channels beyond PlausibleBounds (flag kImplausible)
};

class Kf {
 public:
  using Mat6 = Eigen::Matrix<float, 6, 6>;

  explicit Kf(const KfSettings& settings = KfSettings::typical_mems());

  void reset();

  [[nodiscard]] UpdateStatus update(const MargSample& s);

  [[nodiscard]] const Quat& orientation() const { return q_; }
  [[nodiscard]] bool initialised() const { return initialised_; }
  [[nodiscard]] const Vec3& gyro_bias() const { return bias_; }
  /// Error-state covariance, order [δθ (rad, sensor frame), δb (rad/s)].
  [[nodiscard]] const Mat6& covariance() const { return p_; }
  [[nodiscard]] const KfDiagnostics& diagnostics() const { return diag_; }
  [[nodiscard]] const KfCounters& counters() const { return counters_; }
  [[nodiscard]] const KfSettings& settings() const { return settings_; }

 private:
  void predict(const Vec3& gyr, float dt);
  bool fuse_acc(const Vec3& acc);
  bool fuse_mag(const Vec3& mag);
  void inject(const Eigen::Matrix<float, 6, 1>& dx);
  void condition_covariance();
  void init_covariance();

  KfSettings settings_;
  Quat q_ = quat_identity<float>();
  Vec3 bias_ = Vec3::Zero();
  Mat6 p_ = Mat6::Identity();
  float g_norm_ = 9.81f;
  SampleClock clock_;
  bool initialised_ = false;
  KfDiagnostics diag_{};
  KfCounters counters_{};
};

}  // namespace marg
