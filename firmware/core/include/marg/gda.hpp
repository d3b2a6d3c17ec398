// GDA: Madgwick's gradient-descent MARG orientation filter (Madgwick, Harrison & Vaidyanathan,
// "Estimation of IMU and MARG orientation using a gradient descent algorithm", ICORR 2011), one
// of the comparison rows of the AGOF paper's Table I, as a platform-free float core.
//
// Frames: Madgwick's ˢₑq̂ with his objective f = q* ⊗ d ⊗ q − s, gravity d = [0,0,1] measured
// as +1 at rest and the field reference [bx, 0, bz] (x = horizontal magnetic north, z = up) is
// exactly our convention (conventions.hpp): q rotates sensor → earth, earth frame NWU. No frame
// conversion is needed; tests/baselines checks it (level sensor facing north → identity).
//
// One update (paper, eq. numbers of the ICORR paper):
//   h = q ⊗ m̂ ⊗ q*, b = [√(hx²+hy²), 0, hz]         magnetic distortion compensation (45–46)
//   f = [h(q,g) − â ; h(q,b) − m̂], ∇f = Jᵀ f           objective and gradient (25–34)
//   q̇_ε = ∇f/|∇f|; ω_ε = 2 q* ⊗ q̇_ε; ω_b += ζ ω_ε Δt   gyro bias drift compensation (47–48)
//   q̇ = ½ q ⊗ [0, ω − ω_b] − β q̇_ε; q ← normalise(q + q̇ Δt)                      (42–44, 49)
// The `xio()` preset reproduces x-io's MadgwickAHRS.c (MadgwickAHRSupdate) as the BROAD
// dataset's example code runs it: same step without bias compensation, but with the earth-field
// reference half as long (its `_2bx` holds bx, not 2·bx), every sample's magnetometer value used
// (also the repeated ones), and the start orientation of BROAD's quatFromAccMag.
// Platform-free: no I/O, no heap, no exceptions; fixed-size Eigen types only.
#pragma once

#include <cstdint>

#include "marg/conventions.hpp"
#include "marg/plausibility.hpp"
#include "marg/sample.hpp"

namespace marg {

enum class GdaFieldReference : std::uint8_t {
  Paper,          ///< [bx, 0, bz] from the unit measurement rotated to earth: unit length
  XioHalfLength,  ///< MadgwickAHRS.c: [bx/2, 0, bz/2] (its `_2bx`/`_2bz` hold bx/bz)
};

enum class GdaInit : std::uint8_t {
  Triad,  ///< marg::triad_nwu of the first valid accelerometer/magnetometer pair
  /// BROAD example_code/broad_utils.py quatFromAccMag: columns [x̂, ŷ, ẑ] with z = a,
  /// x = (a × −m) × a, y = z × x, read as a sensor → earth matrix. That equals the true NWU
  /// orientation only when the sensor's y axis points north (as it does at the start of the
  /// BROAD trials); kept to reproduce the published numbers, never for real use.
  BroadExample,
};

struct GdaSettings {
  /// Gain of the normalised gradient step: magnitude of the quaternion-rate correction, rad/s
  /// (the paper: β = √(3/4)·ω̃_β, ω̃_β the mean zero gyro measurement error).
  float beta = 0.0756f;
  /// Bias drift gain, rad/s² per unit of ω_ε (|ω_ε| = 2 for a unit q̇_ε; the paper:
  /// ζ = √(3/4)·ω̃_ζ, ω̃_ζ the gyro bias drift rate). 0 switches the bias estimate off.
  float zeta = 0.003f;
  GdaFieldReference field = GdaFieldReference::Paper;
  GdaInit init = GdaInit::Triad;
  /// Use a magnetometer value that was not refreshed since the last sample (x-io's code has
  /// no notion of freshness: it uses whatever it is handed).
  bool use_stale_mag = false;
  float max_dt_s = 0.1f;          ///< a larger Δt is not integrated (the clock is re-anchored)
  float max_bias_rad_s = 0.2f;    ///< the bias estimate is clamped to this per axis
  /// Plausibility bounds per axis, the AGOF core's (marg/plausibility.hpp): a channel beyond
  /// them is screened out before anything else (counted in counters().implausible); ≤ 0 = none.
  float max_gyro_rad_s = kPlausibleGyroRadS;
  float max_acc_m_s2 = kPlausibleAccMs2;
  float max_mag_uT = kPlausibleMagUt;

  /// The ICORR 2011 paper's filter: unit field reference, bias compensation, gains from the
  /// paper's formulas β = √(3/4)·ω̃_β, ζ = √(3/4)·ω̃_ζ with the gyro error figures of
  /// Madgwick's published listing (ω̃_β = 5 °/s, ω̃_ζ = 0.2 °/s²): β = 0.0756 rad/s,
  /// ζ = 0.0030 rad/s² (the values Tian & Tan's Table I uses for GDA and AGOF).
  [[nodiscard]] static GdaSettings paper();
  /// x-io MadgwickAHRS.c as BROAD ran it: β = 0.12, no bias compensation, half-length field
  /// reference, stale magnetometer values used, BROAD's start orientation, float arithmetic.
  [[nodiscard]] static GdaSettings xio();
};

struct GdaDiagnostics {
  UpdateStatus status = UpdateStatus::WaitingForInit;
  std::uint16_t flags = 0;        ///< marg::flag bits
  float dt_s = 0.0f;              ///< Δt used (0 when not integrated)
  float gradient_norm = 0.0f;     ///< |∇f| before normalisation (0: no correction)
};

struct GdaCounters {
  std::uint32_t samples = 0;
  std::uint32_t advanced = 0;
  std::uint32_t waiting_for_init = 0;
  std::uint32_t bad_time = 0;
  std::uint32_t bad_gyro = 0;
  std::uint32_t acc_rejected = 0;
  std::uint32_t mag_rejected = 0;
  ImplausibleCounters implausible{};  ///< channels beyond PlausibleBounds (flag kImplausible)
};

class Gda {
 public:
  explicit Gda(const GdaSettings& settings = GdaSettings::paper());

  /// Back to the uninitialised state (the next valid acc/mag pair initialises).
  void reset();

  [[nodiscard]] UpdateStatus update(const MargSample& s);

  [[nodiscard]] const Quat& orientation() const { return q_; }
  [[nodiscard]] bool initialised() const { return initialised_; }
  [[nodiscard]] const Vec3& gyro_bias() const { return bias_; }
  [[nodiscard]] const GdaDiagnostics& diagnostics() const { return diag_; }
  [[nodiscard]] const GdaCounters& counters() const { return counters_; }
  [[nodiscard]] const GdaSettings& settings() const { return settings_; }

  /// BROAD's quatFromAccMag start orientation (see GdaInit::BroadExample). False when a
  /// vector is zero/non-finite or the two are parallel.
  [[nodiscard]] static bool broad_example_init(const Vec3& acc, const Vec3& mag, Quat& q);

 private:
  bool try_initialise(const MargSample& s, bool acc_ok, bool mag_ok);

  GdaSettings settings_;
  Quat q_ = quat_identity<float>();
  Vec3 bias_ = Vec3::Zero();
  SampleClock clock_;
  bool initialised_ = false;
  GdaDiagnostics diag_{};
  GdaCounters counters_{};
};

}  // namespace marg
