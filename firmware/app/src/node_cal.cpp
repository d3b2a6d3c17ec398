// The node's calibration sessions behind `cal gyro`, `cal mag ...`, `cal acc ...`
// (docs/protocol.md section 11). The accumulators and fits are firmware/calib's (the same
// code marg-calibrate runs); this file feeds them the mounted, uncalibrated board-axis
// samples, answers status requests and applies a result. Bounded work per sample: one
// accumulator step; after `stop` the fit runs a slice per step (NodeConfig::fit_units_per_step)
// while the node keeps sampling, and the `stop` reply comes when it is over.
#include <cmath>
#include <new>

#include "app/node.hpp"
#include "app/text_writer.hpp"

namespace app {
namespace {

calib::V3 v3(const drivers::Vec3f& v) { return calib::V3{{v.x, v.y, v.z}}; }

void put_list(TextWriter& w, const float* v, int n, int decimals) {
  for (int i = 0; i < n; ++i) {
    if (i > 0) w.ch(',');
    w.fixed(v[i], decimals);
  }
}

/// Direction names without spaces ("+z,-x"; "none" when the mask is empty).
void put_dirs(TextWriter& w, std::uint32_t mask) {
  char buf[40];
  (void)calib::direction_list(mask, buf, sizeof buf);
  if (buf[0] == '\0') {
    w.str("none");
    return;
  }
  for (const char* p = buf; *p != '\0'; ++p)
    if (*p != ' ') w.ch(*p);
}

/// A refusal's text into a nack (spaces kept: it is the reply's detail).
void put_text(proto::Reply& r, const char* s) {
  std::size_t k = 0;
  while (s[k] != '\0' && k < proto::kMaxReplyText) {
    r.text[k] = s[k];
    ++k;
  }
  r.text[k] = '\0';
  r.len = k;
}

}  // namespace

bool Node::cal_busy() const { return session_ != CalSession::None; }

bool Node::cal_allows(proto::Op op) const {
  switch (session_) {
    case CalSession::Mag:
    case CalSession::MagFit: return op == proto::Op::CalMagStatus || op == proto::Op::CalMagStop;
    case CalSession::Acc:
    case CalSession::AccFit: return op == proto::Op::CalAccStatus || op == proto::Op::CalAccStop;
    default: return false;  // gyro: the reply comes when the window is complete
  }
}

void Node::apply_calibration(std::uint32_t part) {
  if (part != 0) {  // made here (0: loaded, its own metadata kept)
    cal_.parts |= part;
    const std::int64_t t = node_time_us();
    cal_.created_s = t > 0 ? static_cast<std::uint32_t>(t / 1000000) : 0u;
    cal_state_ = CalState::Unsaved;
  }
  cal_since_us_ = clock_.now_us();
  sticky_flags_ &= ~nflag::kUncalibrated;
  // The filter starts again on the new calibration: its field reference and bias estimate
  // were learnt on the old one (a magnetometer gate relative to the first field would
  // otherwise reject every corrected sample).
  agof_.restart();
}

void Node::feed_calibration(std::int64_t t_us, const drivers::ImuReading& imu, const drivers::MagReading& mag) {
  if (session_ == CalSession::None) return;
  const calib::V3 a = v3(cal_.mount_imu(imu.acc_m_s2));
  const calib::V3 w = v3(cal_.mount_imu(imu.gyr_rad_s));
  const auto t = static_cast<std::uint64_t>(t_us);
  if (session_ == CalSession::Gyro) {
    const calib::V3 m = v3(cal_.mount_mag(mag.field_uT));
    if (!cal_work_.gyro.add(t, w, a, mag_up_ && mag.fresh ? &m : nullptr)) return;
    finish_gyro();
  } else if (session_ == CalSession::Mag) {
    MagSession& ms = cal_work_.mag;
    if (mag_up_ && mag.fresh) {
      if (ms.waiting) ms.cal.add(ms.m, &ms.a);  // two fresh samples in a row: the older one now
      ms.m = v3(cal_.mount_mag(mag.field_uT));
      ms.a = a;
      ms.waiting = true;
    } else if (ms.waiting) {
      ms.cal.add(ms.m, &ms.a);
      ms.waiting = false;
    }
  } else if (session_ == CalSession::Acc) {
    (void)cal_work_.acc.cal.add(t, a, w);
  }
}

Node::CalOutcome Node::defer_reply(CalSession next, proto::Reply& r) {
  session_ = next;
  pending_id_ = r.req_id;
  pending_text_ = reply_text_;
  r.reason = proto::Reason::Ok;
  return CalOutcome::Deferred;
}

proto::Reply Node::end_session() {
  session_ = CalSession::None;
  proto::Reply r;
  r.node_id = config_.output.node_id;
  r.req_id = pending_id_;
  return r;
}

void Node::send_deferred(proto::Reply& r, const TextWriter& w) {
  r.len = w.size() < proto::kMaxReplyText ? w.size() : proto::kMaxReplyText;
  r.text[r.len] = '\0';
  send_reply(r, pending_text_);
}

void Node::finish_gyro() {
  const calib::GyroResult g = cal_work_.gyro.result();
  proto::Reply r = end_session();
  if (!g.ok()) {
    r.reason = proto::Reason::Failed;
    put_text(r, calib::to_string(g.refusal));
    send_reply(r, pending_text_);
    return;
  }
  for (int k = 0; k < 3; ++k) cal_.gyro_bias_rad_s[k] = g.bias_rad_s[k];
  apply_calibration(Calibration::kGyro);
  TextWriter w(r.text, proto::kMaxReplyText);
  w.str("cal gyro bias_dps=");
  float dps[3], sd[3];
  for (int k = 0; k < 3; ++k) {
    dps[k] = g.bias_rad_s[k] * 57.29577951f;
    sd[k] = g.std_rad_s[k] * 57.29577951f;
  }
  put_list(w, dps, 3, 4);
  w.str(" std_dps=");
  put_list(w, sd, 3, 4);
  w.str(" samples=");
  w.u64(g.samples);
  w.str(" s=");
  w.fixed(g.duration_s, 2);
  send_deferred(r, w);
}

void Node::step_fit() {
  if (session_ == CalSession::MagFit) {
    calib::MagFitWork& work = cal_work_.mag.work;
    if (cal_work_.mag.cal.fit_step(work, config_.fit_units_per_step)) finish_mag(work.r);
  }
  if (session_ == CalSession::AccFit) {
    calib::AccFitWork& work = cal_work_.acc.work;
    if (cal_work_.acc.cal.fit_step(work, config_.fit_units_per_step)) finish_acc(work.r);
  }
}

void Node::finish_acc(const calib::AccResult& f) {
  proto::Reply r = end_session();
  if (!f.ok()) {
    char buf[proto::kMaxReplyText];
    (void)calib::describe(f, buf, sizeof buf);
    nack(r, proto::Reason::Failed, buf);
    send_reply(r, pending_text_);
    return;
  }
  for (int k = 0; k < 3; ++k) {
    cal_.acc_offset_m_s2[k] = f.offset_m_s2[k];
    cal_.acc_scale[k] = f.scale[k];
  }
  apply_calibration(Calibration::kAcc);
  r.reason = proto::Reason::Ok;
  TextWriter w(r.text, proto::kMaxReplyText);
  w.str(proto::op_name(proto::Op::CalAccStop));
  w.str(" offset_m_s2="); put_list(w, f.offset_m_s2.v, 3, 4);
  w.str(" scale="); put_list(w, f.scale.v, 3, 5);
  w.str(" resid_before_m_s2="); w.fixed(f.residual_before_m_s2, 4);
  w.str(" resid_after_m_s2="); w.fixed(f.residual_after_m_s2, 4);
  w.str(" poses="); w.u64(static_cast<std::uint64_t>(f.poses));
  send_deferred(r, w);
}

void Node::finish_mag(const calib::MagResult& f) {
  const calib::MagCalibrator& m = cal_work_.mag.cal;
  proto::Reply r = end_session();
  if (!f.ok()) {
    char buf[proto::kMaxReplyText];
    (void)calib::describe(f, m.settings(), buf, sizeof buf);
    nack(r, proto::Reason::Failed, buf);
    send_reply(r, pending_text_);
    return;
  }
  for (int k = 0; k < 3; ++k) cal_.mag_hard_iron_uT[k] = f.hard_iron_uT[k];
  for (int k = 0; k < 9; ++k) cal_.mag_soft_iron[k] = f.soft_iron[k];
  cal_.mag_coverage = f.coverage;
  cal_.mag_residual_uT = f.residual_after_uT;
  cal_.mag_field_uT = f.field_uT;
  cal_.mag_dip_deg = f.dip_deg;
  apply_calibration(Calibration::kMag);
  r.reason = proto::Reason::Ok;
  TextWriter w(r.text, proto::kMaxReplyText);
  w.str(proto::op_name(proto::Op::CalMagStop));
  w.str(" hard_uT="); put_list(w, f.hard_iron_uT.v, 3, 3);
  w.str(" soft="); put_list(w, f.soft_iron, 9, 4);
  w.str(" field_uT="); w.fixed(f.field_uT, 2);
  w.str(" dip_deg="); w.fixed(f.dip_deg, 2);
  w.str(" coverage_pct="); w.u64(static_cast<std::uint64_t>(f.coverage * 100.0f + 0.5f));
  w.str(" resid_before_uT="); w.fixed(f.residual_before_uT, 3);
  w.str(" resid_after_uT="); w.fixed(f.residual_after_uT, 3);
  w.str(" points="); w.u64(f.points);
  send_deferred(r, w);
}

Node::CalOutcome Node::handle_cal(const proto::Command& c, proto::Reply& r, TextWriter& w) {
  using proto::Op;
  switch (c.op) {
    case Op::CalGyro: {
      calib::GyroSettings s;
      s.duration_s = static_cast<float>(c.u) * 1e-3f;
      new (&cal_work_.gyro) calib::GyroCalibrator(s);
      return defer_reply(CalSession::Gyro, r);  // finish_gyro() answers when the window is complete
    }
    case Op::CalMagStart:
      if (!mag_up_) {
        nack(r, proto::Reason::Unavailable, "no magnetometer");
        return CalOutcome::Answered;
      }
      new (&cal_work_.mag.cal) calib::MagCalibrator();
      cal_work_.mag.waiting = false;
      session_ = CalSession::Mag;
      return CalOutcome::Fields;
    case Op::CalAccStart:
      new (&cal_work_.acc.cal) calib::AccCalibrator();
      session_ = CalSession::Acc;
      return CalOutcome::Fields;
    case Op::CalMagStatus:
    case Op::CalMagStop: {
      if (session_ != CalSession::Mag && session_ != CalSession::MagFit) {
        nack(r, proto::Reason::Unavailable, "no cal mag session");
        return CalOutcome::Answered;
      }
      const calib::MagCalibrator& m = cal_work_.mag.cal;
      const bool fitting = session_ == CalSession::MagFit;
      if (c.op == Op::CalMagStatus) {
        const calib::MagSettings& s = m.settings();
        const bool ready = m.points() >= s.min_points && m.coverage() >= s.min_coverage && m.missing() == 0;
        w.str(" points="); w.u64(static_cast<std::uint64_t>(m.points()));
        w.str(" coverage_pct="); w.u64(static_cast<std::uint64_t>(m.coverage() * 100.0f + 0.5f));
        w.str(" missing="); put_dirs(w, m.missing());
        w.str(" samples="); w.u64(m.samples());
        w.str(" ready="); w.u64(ready ? 1u : 0u);
        w.str(" fitting="); w.u64(fitting ? 1u : 0u);
        return CalOutcome::Fields;
      }
      if (fitting) {
        nack(r, proto::Reason::Busy, "fit running");
        return CalOutcome::Answered;
      }
      // The sample still waiting goes in first; the fit runs a slice per step from now on
      // (step_fit()); finish_mag() answers.
      if (cal_work_.mag.waiting) {
        cal_work_.mag.cal.add(cal_work_.mag.m, &cal_work_.mag.a);
        cal_work_.mag.waiting = false;
      }
      m.fit_begin(cal_work_.mag.work);
      return defer_reply(CalSession::MagFit, r);
    }
    case Op::CalAccStatus:
    case Op::CalAccStop: {
      if (session_ != CalSession::Acc && session_ != CalSession::AccFit) {
        nack(r, proto::Reason::Unavailable, "no cal acc session");
        return CalOutcome::Answered;
      }
      const calib::AccCalibrator& a = cal_work_.acc.cal;
      const bool fitting = session_ == CalSession::AccFit;
      if (c.op == Op::CalAccStatus) {
        const std::uint32_t all = (1u << calib::kDirections) - 1u;
        w.str(" poses="); w.u64(static_cast<std::uint64_t>(a.poses()));
        w.str(" faces="); put_dirs(w, a.faces());
        w.str(" missing="); put_dirs(w, all & ~a.faces());
        w.str(" last="); w.str(calib::to_string(a.last_check()));
        w.str(" ready="); w.u64((a.faces() & all) == all ? 1u : 0u);
        w.str(" fitting="); w.u64(fitting ? 1u : 0u);
        return CalOutcome::Fields;
      }
      if (fitting) {
        nack(r, proto::Reason::Busy, "fit running");
        return CalOutcome::Answered;
      }
      // The fit runs a slice per step from now on (step_fit()); finish_acc() answers.
      a.fit_begin(cal_work_.acc.work);
      return defer_reply(CalSession::AccFit, r);
    }
    case Op::CalSet:
      return set_cal(c, r);
    default:
      nack(r, proto::Reason::UnknownCommand, "");
      return CalOutcome::Answered;
  }
}

Node::CalOutcome Node::set_cal(const proto::Command& c, proto::Reply& r) {
  using proto::CalKey;
  const float* v = c.v;
  float* dst = nullptr;
  std::uint32_t part = 0;
  std::size_t n = 3;
  switch (c.key) {
    case CalKey::GyroBias: dst = cal_.gyro_bias_rad_s; part = Calibration::kGyro; break;
    case CalKey::AccOffset: dst = cal_.acc_offset_m_s2; part = Calibration::kAcc; break;
    case CalKey::AccScale: dst = cal_.acc_scale; part = Calibration::kAcc; break;
    case CalKey::MagHard: dst = cal_.mag_hard_iron_uT; part = Calibration::kMag; break;
    case CalKey::MagSoft: dst = cal_.mag_soft_iron; part = Calibration::kMag; n = 9; break;
    case CalKey::ImuMount: dst = cal_.imu_mount; part = Calibration::kMount; n = 9; break;
    case CalKey::MagMount: dst = cal_.mag_mount; part = Calibration::kMount; n = 9; break;
  }
  if (c.key == CalKey::ImuMount || c.key == CalKey::MagMount) {
    // A rotation: orthonormal rows, determinant +1 (what the record loader accepts too).
    bool ok = true;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const float d = v[3 * i] * v[3 * j] + v[3 * i + 1] * v[3 * j + 1] + v[3 * i + 2] * v[3 * j + 2];
        ok = ok && std::fabs(d - (i == j ? 1.0f : 0.0f)) < 1e-3f;
      }
    const float det = v[0] * (v[4] * v[8] - v[5] * v[7]) - v[1] * (v[3] * v[8] - v[5] * v[6]) +
                      v[2] * (v[3] * v[7] - v[4] * v[6]);
    if (!ok || !(det > 0.0f)) {
      nack(r, proto::Reason::OutOfRange, "not a rotation");
      return CalOutcome::Answered;
    }
  }
  for (std::size_t k = 0; k < n; ++k) dst[k] = v[k];
  apply_calibration(part);
  return CalOutcome::Fields;
}

}  // namespace app
