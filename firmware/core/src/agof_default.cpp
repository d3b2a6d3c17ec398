// AgofSettings::product_default(): the output of tools/tune-agof (docs/agof-tuning.md), kept
// in its own file so that the tuning cache (keyed by a hash of the other core sources) stays
// valid when only the default changes.
#include "marg/agof.hpp"

namespace marg {

AgofSettings AgofSettings::product_default() {
  // Exactly the output of tools/tune-agof on all BROAD and TYREX trials (docs/agof-tuning.md,
  // "Output on all trials"): coordinate descent from the paper preset, with the two product
  // features that never act on those recordings (re-convergence, IMU-only start) fixed first.
  // Every other field keeps the paper preset's value. Its own score there is in-sample; the
  // cross-validated one is in docs/agof-tuning.md.
  AgofSettings s = paper();
  s.recover_angle_rad = 10.0f * kPi<float> / 180.0f;  // recover_deg=10 (fixed before the descent)
  s.imu_after_s = 1.0f;                               // (fixed before the descent)
  s.acc_lp_tau_s = 3.0f;
  s.rest_gyro_rad_s = 0.28f;
  s.max_reject_s = 0.0f;
  s.zeta = 0.0f;
  s.mag_heading_only = true;
  s.acc_gate_m_s2 = 2.0f;
  s.mag_gate_uT = 12.0f;
  s.beta = 0.03f;
  s.startup_s = 3.0f;
  s.field_window = true;
  s.mag_offset = true;
  s.heading_zeta = 0.001f;
  s.tangent_step = true;
  return s;
}

AgofSettings AgofSettings::product_default_fixed() {
  AgofSettings s = product_default();
  s.mag_offset = false;     // float core only (to_fixed() refuses it)
  s.heading_zeta = 0.0f;    // float core only (to_fixed() refuses it)
  return s;
}

}  // namespace marg
