// AgofSettings::product_default(): the output of tools/tune-agof (docs/agof-tuning.md), kept
// in its own file so that the tuning cache (keyed by a hash of the other core sources) stays
// valid when only the default changes.
#include "marg/agof.hpp"

namespace marg {
namespace {

/// What the product default and the fixed core's default share: the paper preset with the
/// product features fixed before the descent (re-convergence, IMU-only start, the start-up
/// phase that re-convergence runs) and the settings both cores implement on which the two
/// agree.
AgofSettings shared_defaults() {
  AgofSettings s = AgofSettings::paper();
  s.recover_angle_rad = 10.0f * kPi<float> / 180.0f;  // recover_deg=10 (fixed before the descent)
  s.imu_after_s = 1.0f;                               // (fixed before the descent)
  s.startup_s = 3.0f;                                 // (fixed before the descent)
  s.acc_lp_tau_s = 3.0f;
  s.rest_gyro_rad_s = 0.28f;
  s.zeta = 0.0f;
  s.mag_heading_only = true;
  s.field_window = true;
  s.acc_gate_m_s2 = 2.0f;
  s.mag_gate_uT = 12.0f;
  s.tangent_step = true;
  return s;
}

}  // namespace

AgofSettings AgofSettings::product_default() {
  // Exactly the output of tools/tune-agof on all BROAD and TYREX trials (docs/agof-tuning.md,
  // "Output on all trials"): coordinate descent from the paper preset, with the product
  // features that never act on those recordings (re-convergence, IMU-only start) and the
  // start-up phase that re-convergence runs fixed first. Every other field keeps the paper
  // preset's value. Its own score there is in-sample; the cross-validated one is in
  // docs/agof-tuning.md.
  AgofSettings s = shared_defaults();
  s.beta = 0.05f;
  s.max_reject_s = 20.0f;        // (these two are fixed before the descent:
  s.field_consistent_s = 3.0f;  //  tools/tune-agof says why)
  s.rested_heading_beta = 0.005f;
  s.mag_offset = true;
  s.mag_catchup = 2.0f;
  s.heading_zeta = 0.0003f;
  return s;
}

AgofSettings AgofSettings::product_default_fixed() {
  // The settings both cores implement, as the procedure chose them before the float-only
  // heading gain after a rest existed (session 5's output without its float-only parts). The
  // present product default without its float-only parts is not used: by the procedure's
  // objective it scores worse (much worse on BROAD, a little better on TYREX:
  // docs/agof-tuning.md, ablation "fixed core's default (float-only off)", against the
  // `agof-fixed` rows of docs/results.md), since its larger β and its re-learning were
  // chosen beside the small heading gain after a rest that only the float core has.
  AgofSettings s = shared_defaults();
  s.beta = 0.03f;
  s.max_reject_s = 0.0f;
  return s;
}

}  // namespace marg
