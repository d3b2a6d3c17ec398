// AGOF fixed-point core: one update per sample, step for step the float core (agof.cpp), in
// integers only (no float or double in this file or the others of this core, listed in
// agof_fixed_detail.hpp). Formats: agof_fixed.hpp and docs/fixed-point.md. Which products are
// 64-bit is said where they are (mul64).
#include "agof_fixed_detail.hpp"

namespace marg {
using namespace fixed_detail;


AgofFixed::AgofFixed(const AgofFixedSettings& settings) : settings_(settings) { reset(); }

void AgofFixed::reset() {
  q_ = QuatQ30{};
  for (int i = 0; i < 3; ++i) {
    acc_lp_[i] = rest_gyr_lp_[i] = rest_acc_lp_[i] = 0;
    bias_[i] = 0;
    b_ref_[i] = m_prev_[i] = 0;
  }
  b_ref_[0] = m_prev_[0] = fx::kOneQ15;
  rest_us_ = 0;
  g_norm_q16_ = 9 * 65536 + 53084;  // 9.81, as the float core's reset (unused until init)
  m0_norm_q16_ = 50 * 65536;
  acc_reject_us_ = mag_reject_us_ = since_init_us_ = 0;
  last_t_us_ = 0;
  have_time_ = false;
  initialised_ = false;
  recover_us_ = wait_start_us_ = 0;
  waiting_ = recovering_ = win_active_ = have_field_ = false;
  win_norm_ = win_v_ = 0;
  win_n_ = 0;
  recover_total_us_ = 0;
  dtc_[0].dt_us = dtc_[1].dt_us = 0;
  dtc_next_ = dtc_cur_ = 0;
  dt_recomputed_ = 0;
  diag_ = AgofFixedDiagnostics{};
  counters_ = AgofFixedCounters{};
}

void AgofFixed::set_gyro_bias(const i32 bias_q30[3]) {
  for (int i = 0; i < 3; ++i) bias_[i] = fx::clamp32(bias_q30[i], settings_.max_bias_q30);
}

void AgofFixed::update_dt_constants(i32 dt_us) {
  if (dtc_[dtc_cur_].dt_us == dt_us) return;
  const std::uint8_t other = static_cast<std::uint8_t>(dtc_cur_ ^ 1u);
  if (dtc_[other].dt_us == dt_us) {
    dtc_cur_ = other;
    return;
  }
  dtc_cur_ = dtc_next_;
  dtc_next_ = static_cast<std::uint8_t>(dtc_next_ ^ 1u);
  ++dt_recomputed_;
  DtConstants& c = dtc_[dtc_cur_];
  c.dt_us = dt_us;
  const i64 dt = dt_us;
  c.dt_q30 = sat32(fx::div_round(fx::shl64(dt, 30), 1000000));
  c.beta_dt_q30 = rshr32(mul64(settings_.beta_q24, c.dt_q30), qfmt::kGain);
  c.startup_beta_dt_q30 = rshr32(mul64(settings_.startup_beta_q24, c.dt_q30), qfmt::kGain);
  c.zeta_dt = Coef::from(mul64(settings_.zeta_q30, c.dt_q30), qfmt::kZeta + qfmt::kDt);
  const auto k = [dt](i64 tau_us) { return Coef::from(fx::div_round(fx::shl64(dt, 30), tau_us + dt), 30); };
  c.k_acc_lp = k(settings_.acc_lp_tau_us);
  c.k_acc_lp_startup = k(kStartupLpTauUs);
  c.k_rest_lp = k(kRestLpTauUs);
  c.k_rest_bias = k(settings_.rest_bias_tau_us);
}

bool AgofFixed::vector_ok(const i32 (&v)[3], bool valid, i32 range, i32 bound, std::uint32_t& implausible) {
  if (!valid) return false;  // non-finite at the boundary
  if (bound > 0)
    for (int i = 0; i < 3; ++i)
      if (fx::uabs32(v[i]) > static_cast<u32>(bound)) {
        diag_.flags |= flag::kImplausible;
        ++implausible;
        return false;
      }
  if (all_zero(v)) return false;
  if (range > 0)
    for (int i = 0; i < 3; ++i)
      if (fx::uabs32(v[i]) >= static_cast<u32>(range)) return false;  // saturated
  return true;
}

bool AgofFixed::learn_field(const i32 (&mag)[3], const i32 (&q15)[4]) {
  // The float core's learn_field(): north on the field's horizontal part as the estimate sees it.
  i32 mu[3];
  const i64 m64[3] = {mag[0], mag[1], mag[2]};
  if (!fx::unit15(m64, mu)) return false;
  Rot r;
  rotation(q15, r);
  i64 e[3];
  rotate_q15(r, mu, e);  // Q30
  const i32 e0 = sat32(e[0]), e1 = sat32(e[1]);
  const i64 hz = static_cast<i64>(fx::isqrt64(static_cast<u64>(mul64(e0, e0)) + static_cast<u64>(mul64(e1, e1))));
  const i64 nb[3] = {hz, 0, e[2]};
  if (!fx::unit15(nb, b_ref_)) return false;
  for (int i = 0; i < 3; ++i) m_prev_[i] = mu[i];
  m0_norm_q16_ = sat32(norm3(mag));
  have_field_ = true;
  win_norm_ = win_v_ = 0;
  win_n_ = 0;
  win_active_ = settings_.field_window;
  return true;
}

bool AgofFixed::try_initialise(const MargSampleQ& s, bool acc_ok, bool mag_ok, bool gyro_ok) {
  if (!acc_ok) return false;
  QuatQ30 q0;
  const bool with_field = settings_.use_mag && mag_ok && s.mag_fresh && triad_q30(s.acc, s.mag, q0);
  if (!with_field) {
    if (settings_.use_mag) {
      if (settings_.imu_after_us <= 0) return false;
      if (!waiting_) {
        waiting_ = true;
        wait_start_us_ = s.t_us;
      }
      if (s.t_us - wait_start_us_ < settings_.imu_after_us) return false;
    }
    // Heading 0: TRIAD with a sensor axis away from the vertical (|up_x| < 0.9) as the field.
    const i64 ax2 = mul64(s.acc[0], s.acc[0]);
    const i64 n2 = ax2 + mul64(s.acc[1], s.acc[1]) + mul64(s.acc[2], s.acc[2]);
    const bool use_x = ax2 < n2 - n2 / 5 - n2 / 100;  // up_x² < 0.81
    const i32 axis[3] = {use_x ? 65536 : 0, use_x ? 0 : 65536, 0};
    if (!triad_q30(s.acc, axis, q0)) return false;
  }
  q_ = q0;
  i32 q15[4];
  q15_of(q0, q15);
  for (int i = 0; i < 3; ++i) {
    acc_lp_[i] = sat32(fx::shl64(s.acc[i], qfmt::kAccLp - qfmt::kAcc));
    rest_gyr_lp_[i] = gyro_ok ? sat32(fx::shl64(s.gyr[i], qfmt::kRestGyr - qfmt::kGyr)) : 0;
    rest_acc_lp_[i] = sat32(fx::shl64(s.acc[i], qfmt::kAccLp - qfmt::kAcc));
  }
  rest_us_ = 0;
  g_norm_q16_ = settings_.gravity_q16 > 0 ? settings_.gravity_q16 : sat32(norm3(s.acc));
  have_field_ = false;
  if (with_field) {
    if (!learn_field(s.mag, q15)) return false;
    // TRIAD puts north on the field's horizontal part: as the float core, b_ref from R(q₀) m̂
    // with its west component dropped.
    Rot r;
    rotation(q15, r);
    i64 e[3];
    rotate_q15(r, m_prev_, e);  // Q30
    e[1] = 0;
    if (!fx::unit15(e, b_ref_)) return false;
  } else {
    b_ref_[0] = fx::kOneQ15;
    b_ref_[1] = b_ref_[2] = 0;
    Rot r;
    rotation(q15, r);
    i64 h[3];
    predict(r, b_ref_, h);
    for (int i = 0; i < 3; ++i) m_prev_[i] = fx::clamp32(rshr32(h[i], 15), fx::kOneQ15);
  }
  acc_reject_us_ = mag_reject_us_ = 0;
  since_init_us_ = 0;
  waiting_ = false;
  initialised_ = true;
  return true;
}

UpdateStatus AgofFixed::update(const MargSampleQ& s) {
  ++counters_.samples;
  // Field by field (a struct assignment becomes a memset call on Thumb-1).
  diag_.status = UpdateStatus::WaitingForInit;
  diag_.flags = 0;
  diag_.dt_us = diag_.gain_q24 = diag_.acc_norm_error_q16 = diag_.mag_norm_error_q16 = 0;
  for (int i = 0; i < 3; ++i) diag_.gyro_bias_q30[i] = bias_[i];
  if (!valid()) {
    ++counters_.waiting_for_init;
    return diag_.status = UpdateStatus::WaitingForInit;
  }

  bool gyro_ok = (s.valid & MargSampleQ::kGyrValid) != 0;
  if (gyro_ok && settings_.max_gyro_q20 > 0) {
    const u32 lim = static_cast<u32>(settings_.max_gyro_q20);
    if (fx::uabs32(s.gyr[0]) > lim || fx::uabs32(s.gyr[1]) > lim || fx::uabs32(s.gyr[2]) > lim) {
      gyro_ok = false;  // beyond any gyro's output: skipped like a non-finite reading
      diag_.flags |= flag::kImplausible;
      ++counters_.gyro_implausible;
    }
  }
  const bool acc_ok = vector_ok(s.acc, (s.valid & MargSampleQ::kAccValid) != 0, settings_.acc_range_q16,
                                settings_.max_acc_q16, counters_.acc_implausible);
  const bool mag_ok = settings_.use_mag &&
                      vector_ok(s.mag, (s.valid & MargSampleQ::kMagValid) != 0, settings_.mag_range_q16,
                                settings_.max_mag_q16, counters_.mag_implausible);
  if (!acc_ok) diag_.flags |= flag::kAccInvalid | flag::kAccRejected;
  if (!mag_ok) diag_.flags |= settings_.use_mag ? flag::kMagInvalid | flag::kMagRejected : flag::kMagRejected;
  if (!s.mag_fresh) diag_.flags |= flag::kMagStale;

  if (!initialised_) {
    if (try_initialise(s, acc_ok, mag_ok, gyro_ok)) {
      last_t_us_ = s.t_us;
      have_time_ = true;
      ++counters_.advanced;
      diag_.flags &= static_cast<std::uint16_t>(~(flag::kAccRejected | flag::kMagRejected));
      if (!have_field_) {
        diag_.flags |= flag::kImuOnly | flag::kMagRejected;
        ++counters_.imu_only;
      }
      return diag_.status = UpdateStatus::Initialised;
    }
    ++counters_.waiting_for_init;
    return diag_.status = UpdateStatus::WaitingForInit;
  }

  // Stamps far apart in either direction: the difference is taken without overflow.
  const i64 dt_us = have_time_ ? static_cast<i64>(static_cast<u64>(s.t_us) - static_cast<u64>(last_t_us_)) : 0;
  if (dt_us <= 0 || dt_us > settings_.max_dt_us) {
    last_t_us_ = s.t_us;
    have_time_ = true;
    ++counters_.bad_time;
    return diag_.status = UpdateStatus::BadTime;
  }
  if (!gyro_ok) {
    ++counters_.bad_gyro;
    return diag_.status = UpdateStatus::BadGyro;
  }
  last_t_us_ = s.t_us;
  update_dt_constants(static_cast<i32>(dt_us));
  const DtConstants& c = dtc_[dtc_cur_];
  diag_.dt_us = static_cast<i32>(dt_us);
  since_init_us_ += dt_us;
  const bool startup = since_init_us_ <= settings_.startup_us;
  if (startup) diag_.flags |= flag::kStartup;
  if (!startup) recovering_ = false;
  if (recovering_) diag_.flags |= flag::kRecovering;

  if (settings_.gyro_range_q20 > 0)
    for (int i = 0; i < 3; ++i)
      if (fx::uabs32(s.gyr[i]) >= static_cast<u32>(settings_.gyro_range_q20)) diag_.flags |= flag::kGyroSaturated;

  // 1. Gyro with bias removed; θ = ω_c Δt / 2 (Q20 × Q30 → Q29: 3 64-bit products).
  i32 theta[3];
  for (int i = 0; i < 3; ++i) {
    const i32 wc = sat32(static_cast<i64>(s.gyr[i]) - rshr64(bias_[i], qfmt::kBias - qfmt::kGyr));
    theta[i] = rshr32(mul64(wc, c.dt_q30), qfmt::kGyr + qfmt::kDt - qfmt::kTheta + 1);
  }

  // Low-pass of the accelerometer in the strapdown frame (AgofSettings::acc_lp_tau_s), kept
  // in the sensor frame as the float core does it (advance_lp()).
  i32 acc_in[3] = {s.acc[0], s.acc[1], s.acc[2]};
  if (settings_.acc_lp_tau_us > 0) {
    advance_lp(theta, acc_lp_);
    if (acc_ok) {
      const Coef& k = startup ? c.k_acc_lp_startup : c.k_acc_lp;  // shorter τ in start-up
      for (int i = 0; i < 3; ++i) {
        const i32 a20 = sat32(fx::shl64(s.acc[i], qfmt::kAccLp - qfmt::kAcc));
        acc_lp_[i] = sat32(acc_lp_[i] + k.mul(fx::sub_sat(a20, acc_lp_[i])));
        acc_in[i] = acc_lp_[i];  // Q20: only its direction is used
      }
    }
  }

  i32 q15[4];
  q15_of(q_, q15);
  Rot r;
  rotation(q15, r);

  // 2. Adaptive measurement vectors. A, M and the predictions in Q30 (int64).
  const i64 h_g[3] = {r.r30[6], r.r30[7], r.r30[8]};  // h(q, [0,0,1]) = third row of R
  i32 hg15[3];
  for (int i = 0; i < 3; ++i) hg15[i] = fx::clamp32(rshr32(r.r30[6 + i], 15), fx::kOneQ15);  // = h_g, int32 shift
  i64 A[3] = {h_g[0], h_g[1], h_g[2]};  // rejected: predicted gravity, rows carry no error
  i32 a15[3];
  bool acc_used = false;
  if (acc_ok) {
    diag_.acc_norm_error_q16 = sat32(norm3_fast(s.acc) - g_norm_q16_);
    bool use = startup || settings_.acc_gate_q16 <= 0 || norm_within(s.acc, g_norm_q16_, settings_.acc_gate_q16);
    if (!use) {
      diag_.flags |= flag::kAccDisturbed;
      if (settings_.max_reject_us > 0 && acc_reject_us_ >= settings_.max_reject_us) {
        use = true;
        diag_.flags |= flag::kRejectTimeout;
        ++counters_.reject_timeouts;
      }
    }
    if (use && fx::unit15(acc_in, a15)) {
      for (int i = 0; i < 3; ++i) A[i] = fx::shl64(a15[i], 15);
      acc_reject_us_ = 0;
      acc_used = true;
    } else {
      diag_.flags |= flag::kAccRejected;
      acc_reject_us_ += dt_us;
    }
  }

  i32 b15[3] = {b_ref_[0], b_ref_[1], b_ref_[2]};
  i64 M[3];  // set on both paths below
  i32 m_unit[3];
  m_unit[0] = m_unit[1] = m_unit[2] = 0;
  bool mag_used = false;
  bool field_in_use = false;
  if (mag_ok && (s.mag_fresh || settings_.use_stale_mag)) {
    if (!have_field_ && learn_field(s.mag, q15))  // a field after an accelerometer-only start
      for (int i = 0; i < 3; ++i) b15[i] = b_ref_[i];
    (void)fx::unit15(s.mag, m_unit);  // mag_ok: not zero
    i64 e[3];
    rotate_q15(r, m_unit, e);  // unit field in the earth frame, Q30
    diag_.mag_norm_error_q16 = sat32(norm3_fast(s.mag) - m0_norm_q16_);
    bool disturbed = settings_.mag_gate_q16 > 0 && !norm_within(s.mag, m0_norm_q16_, settings_.mag_gate_q16);
    if (win_active_) {
      // Start-up window: |m₀| and the reference from the sums over the phase; the vertical
      // part against the accelerometer (â·m̂), as the float core.
      if (startup && !recovering_) {
        if (acc_used) {
          win_norm_ += norm3_fast(s.mag);
          win_v_ += rshr64(static_cast<i64>(mul16(a15[0], m_unit[0])) + mul16(a15[1], m_unit[1]) + mul16(a15[2], m_unit[2]), 15);
          ++win_n_;
        }
      } else {
        if (win_n_ > 0) {
          const i64 v = fx::clamp64(fx::div_round(win_v_, win_n_), fx::kOneQ15);  // Q15
          const i64 h = static_cast<i64>(fx::isqrt64(static_cast<u64>((static_cast<i64>(1) << 30) - v * v)));
          const i64 nb[3] = {h, 0, v};
          if (fx::unit15(nb, b_ref_)) {
            m0_norm_q16_ = sat32(fx::div_round(win_norm_, win_n_));
            for (int i = 0; i < 3; ++i) b15[i] = b_ref_[i];
            diag_.mag_norm_error_q16 = sat32(norm3_fast(s.mag) - m0_norm_q16_);
            disturbed = settings_.mag_gate_q16 > 0 && !norm_within(s.mag, m0_norm_q16_, settings_.mag_gate_q16);
          }
        }
        win_active_ = false;
      }
    }
    if (startup) disturbed = false;
    if (disturbed) {
      diag_.flags |= flag::kMagDisturbed;
      if (settings_.max_reject_us > 0 && mag_reject_us_ >= settings_.max_reject_us) {
        // The field has changed for good: re-learn the reference from the current estimate
        // (the field as it sees it, west component included: no heading jump).
        if (fx::unit15(e, b_ref_)) {
          m0_norm_q16_ = sat32(norm3(s.mag));
          for (int i = 0; i < 3; ++i) b15[i] = b_ref_[i];
          disturbed = false;
          diag_.flags |= flag::kRejectTimeout;
          ++counters_.reject_timeouts;
        }
      }
    }
    if (!disturbed) {
      for (int i = 0; i < 3; ++i) M[i] = fx::shl64(m_unit[i], 15);
      mag_used = true;
      mag_reject_us_ = 0;
      if (settings_.mag_heading_only && !startup) {
        // Heading-only field: the measured horizontal direction about h_g, the reference's dip.
        const i32 d15 = rshr32(mul16(m_unit[0], hg15[0]) + mul16(m_unit[1], hg15[1]) + mul16(m_unit[2], hg15[2]), 15);
        i32 hz[3];
        for (int i = 0; i < 3; ++i) hz[i] = m_unit[i] - rshr32(mul16(d15, hg15[i]), 15);
        const i32 hn2 = mul16(hz[0], hz[0]) + mul16(hz[1], hz[1]) + mul16(hz[2], hz[2]);  // Q30
        i32 hu[3];
        if (hn2 > 1074 && fx::unit15(hz, hu)) {  // |hz| > 1e-3
          const i32 bh = static_cast<i32>(fx::isqrt32(static_cast<u32>(mul16(b15[0], b15[0]) + mul16(b15[1], b15[1]))));
          for (int i = 0; i < 3; ++i) M[i] = static_cast<i64>(mul16(bh, hu[i])) + mul16(b15[2], hg15[i]);
        }
      }
      field_in_use = true;
    }
  }
  if (!mag_used) {
    // Adaptive reference: the last measurement vector carried to earth and back; without
    // any field (6D), a horizontal earth vector.
    diag_.flags |= flag::kMagRejected;
    mag_reject_us_ += dt_us;
    if (have_field_) {
      i64 be[3];
      rotate_q15(r, m_prev_, be);  // Q30
      for (int i = 0; i < 3; ++i) b15[i] = fx::clamp32(rshr32(be[i], 15), fx::kOneQ15);
    } else {
      b15[0] = fx::kOneQ15;
      b15[1] = b15[2] = 0;
    }
  }
  i64 h_b[3];  // the predicted field, Q30 (r and b15 do not change below)
  predict(r, b15, h_b);
  if (!mag_used)
    for (int i = 0; i < 3; ++i) M[i] = h_b[i];
  if (!have_field_ || !settings_.use_mag ||
      (settings_.imu_after_us > 0 && mag_reject_us_ >= settings_.imu_after_us)) {
    diag_.flags |= flag::kImuOnly;
    ++counters_.imu_only;
  }
  if (diag_.flags & flag::kAccRejected) ++counters_.acc_rejected;
  if (diag_.flags & flag::kMagRejected) ++counters_.mag_rejected;

  // Fast re-convergence (the float core's rule): inclination and the heading TRIAD would
  // see, (1 − cos θ_i) + (1 − cos θ_h) > 1 − cos θ ⇔ (1 − cos θ_i + cos θ)·S > D with
  // cos θ_h = D/S; Q30 from the Q15 vectors.
  if (settings_.recover_time_us > 0) {
    i64 ic = fx::kOneQ30, dd = 1, ss = 1;  // no information: cos = 1
    if (acc_used) {
      ic = static_cast<i64>(mul16(hg15[0], a15[0])) + mul16(hg15[1], a15[1]) + mul16(hg15[2], a15[2]);
      if (field_in_use) {
        i32 mp[3], hp[3];
        i32 m15[3], h15[3];
        for (int i = 0; i < 3; ++i) {
          m15[i] = fx::clamp32(rshr32(sat32(M[i]), 15), fx::kOneQ15);
          h15[i] = fx::clamp32(rshr32(sat32(h_b[i]), 15), fx::kOneQ15);
        }
        const i32 ma = rshr32(mul16(m15[0], a15[0]) + mul16(m15[1], a15[1]) + mul16(m15[2], a15[2]), 15);
        const i32 ha = rshr32(mul16(h15[0], a15[0]) + mul16(h15[1], a15[1]) + mul16(h15[2], a15[2]), 15);
        for (int i = 0; i < 3; ++i) {
          mp[i] = m15[i] - rshr32(mul16(ma, a15[i]), 15);
          hp[i] = h15[i] - rshr32(mul16(ha, a15[i]), 15);
        }
        const i64 nm = static_cast<i64>(mul16(mp[0], mp[0])) + mul16(mp[1], mp[1]) + mul16(mp[2], mp[2]);
        const i64 nh = static_cast<i64>(mul16(hp[0], hp[0])) + mul16(hp[1], hp[1]) + mul16(hp[2], hp[2]);
        const i64 p = rshr64(mul64(sat32(nm), sat32(nh)), 30);  // Q30
        if (p > 107374) {  // 1e-4
          ss = static_cast<i64>(fx::isqrt64(static_cast<u64>(p) << 30));  // Q30
          dd = static_cast<i64>(mul16(mp[0], hp[0])) + mul16(mp[1], hp[1]) + mul16(mp[2], hp[2]);
        }
      }
    }
    const auto off = [&](i64 cth) {
      if (ss == 1) return ic < cth;
      return rshr64(mul64(sat32(fx::kOneQ30 - ic + cth), sat32(ss)), 30) > dd;
    };
    if (!startup) {
      recover_us_ = off(settings_.recover_cos_q30) ? recover_us_ + dt_us : 0;
      if (recover_us_ >= settings_.recover_time_us) {
        since_init_us_ = 0;  // from the next sample on
        recover_us_ = 0;
        recover_total_us_ = 0;
        recovering_ = true;
        ++counters_.recoveries;
      }
    } else if (recovering_) {
      recover_total_us_ += dt_us;
      if (off(settings_.recover_fine_cos_q30) && recover_total_us_ < 4 * settings_.startup_us &&
          since_init_us_ > settings_.startup_us / 2)
        since_init_us_ = settings_.startup_us / 2;
    }
  }

  // 3–4. Residual and the Gauss–Newton direction Δq = q ⊗ z (gn_direction(), the float
  //      core's 3×3 form), from 15-bit predictions and a block-floating-point residual.
  // ε in Q29 (|ε| ≤ 2 per component: within int32), then 14-bit mantissas.
  const i32 eps[6] = {rshr32(h_g[0] - A[0], 1), rshr32(h_g[1] - A[1], 1), rshr32(h_g[2] - A[2], 1),
                      rshr32(h_b[0] - M[0], 1), rshr32(h_b[1] - M[1], 1), rshr32(h_b[2] - M[2], 1)};
  i32 e14[6];
  int esh = 0;
  i32 x[4];  // q̇_ε = q ⊗ x, Q15 unit, or zero: no correction
  x[0] = x[1] = x[2] = x[3] = 0;  // (element stores: an aggregate zero becomes a memset call on Thumb-1)
  if (fx::block_bits32<6>(eps, e14, esh, 14)) {
    i32 hb15[3];
    for (int i = 0; i < 3; ++i) hb15[i] = fx::clamp32(rshr32(h_b[i], 15), fx::kOneQ15);
    i64 z[4];
    const int rc = gn_direction(hg15, hb15, b15, e14, settings_.tangent_step, z);
    if (rc == 1) {
      diag_.flags |= flag::kSolveFailed;
      ++counters_.solve_failed;
    } else if (rc == 0) {
      (void)fx::unit15(z, x);  // z = 0 (no direction) leaves x zero
    }
  }

  // 5. Simplified fusion: q ← normalise(q + q ⊗ ([0, θ] − β Δt x)).
  const i32 beta_dt = startup ? c.startup_beta_dt_q30 : c.beta_dt_q30;
  diag_.gain_q24 = startup ? settings_.startup_beta_q24 : settings_.beta_q24;
  i32 step[4];  // Q29
  step[0] = -rshr32(mul32x16(beta_dt, x[0]), 16);
  for (int i = 0; i < 3; ++i) step[1 + i] = fx::sub_sat(theta[i], rshr32(mul32x16(beta_dt, x[1 + i]), 16));
  i64 qn[4];
  quat_step(q_, step, qn);
  (void)normalise_into(qn, q_);  // all-zero is unreachable; the previous state is kept then

  // 6. Gyro bias: rest detection (low-passed gyro) or ω_e = vec(2 q* ⊗ q̇_ε), b += ζ ω_e Δt.
  bool at_rest = false;
  if (settings_.rest_gyro_q24 > 0) {
    i32 dg[3], da[3];
    for (int i = 0; i < 3; ++i) {
      const i32 g24 = sat32(fx::shl64(s.gyr[i], qfmt::kRestGyr - qfmt::kGyr));
      rest_gyr_lp_[i] = sat32(rest_gyr_lp_[i] + c.k_rest_lp.mul(fx::sub_sat(g24, rest_gyr_lp_[i])));
      dg[i] = fx::sub_sat(g24, rest_gyr_lp_[i]);
      const i32 a20 = sat32(fx::shl64(s.acc[i], qfmt::kAccLp - qfmt::kAcc));
      if (acc_ok) rest_acc_lp_[i] = sat32(rest_acc_lp_[i] + c.k_rest_lp.mul(fx::sub_sat(a20, rest_acc_lp_[i])));
      da[i] = fx::sub_sat(a20, rest_acc_lp_[i]);
    }
    const bool still = acc_ok && sq_norm_less(dg, settings_.rest_gyro_q24) &&
                       sq_norm_less(rest_gyr_lp_, settings_.rest_max_rate_q24) &&
                       sq_norm_less(da, settings_.rest_acc_q20);
    rest_us_ = still ? rest_us_ + dt_us : 0;
    at_rest = rest_us_ >= settings_.rest_time_us;
  }
  if (at_rest) {
    diag_.flags |= flag::kAtRest;
    for (int i = 0; i < 3; ++i) {
      const i64 lp30 = fx::shl64(rest_gyr_lp_[i], qfmt::kBias - qfmt::kRestGyr);
      const i64 nb = bias_[i] + c.k_rest_bias.mul(sat32(lp30 - bias_[i]));
      bias_[i] = sat32(fx::clamp64(nb, settings_.max_bias_q30));
    }
  } else if (c.zeta_dt.m != 0) {  // ζΔt = 0 adds 0 to a bias every path keeps within its limit
    // ω_e = vec(2 q* ⊗ q ⊗ x) = 2 vec(x), Q30
    for (int i = 0; i < 3; ++i) {
      const i64 nb = bias_[i] + c.zeta_dt.mul(sat32(fx::shl64(x[1 + i], 16)));
      bias_[i] = sat32(fx::clamp64(nb, settings_.max_bias_q30));
    }
  }

  // 7. Remember the measurement vector for the adaptive reference.
  // (M: the measured direction, or its heading-only form, as the float core keeps it.)
  if (mag_used)
    for (int i = 0; i < 3; ++i) m_prev_[i] = fx::clamp32(rshr32(sat32(M[i]), 15), fx::kOneQ15);

  for (int i = 0; i < 3; ++i) diag_.gyro_bias_q30[i] = bias_[i];
  ++counters_.advanced;
  return diag_.status = UpdateStatus::Ok;
}

}  // namespace marg
