// Node application: see node.hpp.
#include "app/node.hpp"

#include "app/line_format.hpp"
#include "proto/frame.hpp"

namespace app {

Node::Node(drivers::ImuDriver& imu, drivers::MagDriver& mag, hal::DataReady& drdy,
           hal::Clock& clock, hal::ByteSink& sink, hal::Storage* storage, const NodeConfig& config)
    : imu_(imu), mag_(mag), drdy_(drdy), clock_(clock), sink_(sink), storage_(storage),
      config_(config), agof_(config.filter) {}

std::uint32_t Node::bus_errors() const {
  return imu_.counters().bus_errors + mag_.counters().bus_errors;
}

hal::Status Node::bring_up_imu() {
  hal::Status s = hal::Status::NotFound;
  for (int i = 0; i < config_.probe_attempts; ++i) {
    s = imu_.init();
    if (s == hal::Status::Ok) return s;
    clock_.sleep_us(config_.probe_retry_us);
  }
  return s;
}

hal::Status Node::bring_up_mag() {
  hal::Status s = hal::Status::NotFound;
  for (int i = 0; i < config_.probe_attempts; ++i) {
    s = mag_.init();
    if (s == hal::Status::Ok) return s;
    clock_.sleep_us(config_.probe_retry_us);
  }
  return s;
}

hal::Status Node::start() {
  report_ = StartupReport{};
  sticky_flags_ = 0;
  report_.imu_init = bring_up_imu();
  report_.mag_init = bring_up_mag();
  mag_up_ = report_.mag_init == hal::Status::Ok;
  if (config_.self_test) {
    if (report_.imu_init == hal::Status::Ok) report_.imu_self_test = imu_.self_test();
    if (mag_up_) report_.mag_self_test = mag_.self_test();
    if (report_.imu_self_test == hal::Status::SelfTestFailed ||
        report_.mag_self_test == hal::Status::SelfTestFailed)
      sticky_flags_ |= nflag::kSelfTestFailed;
    // A self-test ends with a re-init; a bus failure in it leaves the chip to recovery.
    if (report_.imu_self_test != hal::Status::Ok && report_.imu_self_test != hal::Status::SelfTestFailed)
      report_.imu_init = bring_up_imu();
    if (mag_up_ && report_.mag_self_test != hal::Status::Ok &&
        report_.mag_self_test != hal::Status::SelfTestFailed) {
      report_.mag_init = bring_up_mag();
      mag_up_ = report_.mag_init == hal::Status::Ok;
    }
  }

  cal_ = Calibration::identity();
  report_.calibration = storage_ != nullptr ? load_calibration(*storage_, cal_) : hal::Status::NotFound;
  cal_state_ = CalState::Stored;
  cal_since_us_ = clock_.now_us();
  if (report_.calibration != hal::Status::Ok) {
    cal_ = Calibration::identity();
    cal_state_ = CalState::None;
    sticky_flags_ |= nflag::kUncalibrated;
  }

  marg::AgofSettings fs = config_.filter;
  if (config_.pass_ranges_to_filter) {
    fs.gyro_range_rad_s = imu_.gyro_range_rad_s();
    fs.acc_range_m_s2 = imu_.acc_range_m_s2();
    fs.mag_range_uT = mag_.range_uT();
  }
  filter_settings_ = fs;
  session_ = CalSession::None;
  agof_ = NodeFilter(fs);  // bias starts at zero: the stored bias is removed before the filter
  seq_ = 0;
  need_delimiter_ = true;
  since_check_ = 0;
  last_mag_ = drivers::MagReading{};
  return report_.imu_init;
}

void Node::check_imu(bool force) {
  ++counters_.config_checks;
  const hal::Status c = imu_.check_config();
  if (c == hal::Status::Ok && !force) {
    imu_fail_streak_ = 0;
    return;
  }
  if (c == hal::Status::ConfigMismatch || c == hal::Status::WrongId) ++counters_.config_mismatches;
  if (imu_.init() == hal::Status::Ok) {
    ++counters_.recoveries;
    pending_flags_ |= nflag::kRecovered;
  } else {
    ++counters_.recovery_failures;
  }
  imu_fail_streak_ = 0;
}

void Node::check_mag(bool force) {
  ++counters_.config_checks;
  const hal::Status c = mag_up_ ? mag_.check_config() : hal::Status::NotFound;
  if (c == hal::Status::Ok && !force) {
    mag_fail_streak_ = 0;
    return;
  }
  if (c == hal::Status::ConfigMismatch || c == hal::Status::WrongId) ++counters_.config_mismatches;
  const bool was_up = mag_up_;
  mag_up_ = mag_.init() == hal::Status::Ok;
  if (mag_up_) {
    ++counters_.recoveries;
    pending_flags_ |= nflag::kRecovered;
  } else if (was_up || c != hal::Status::NotFound) {
    ++counters_.recovery_failures;
  }
  mag_fail_streak_ = 0;
}

hal::Status Node::send(std::int64_t t_us, std::uint32_t flags, const drivers::ImuReading& imu,
                       const drivers::MagReading& mag) {
  // Held back (stream off, decimation): not sent, no sequence number used; its events
  // ride on the next frame that is sent.
  if (!streaming_ || ++decim_count_ < decimate_) {
    held_flags_ |= flags & kEventFlags;
    return hal::Status::Ok;
  }
  decim_count_ = 0;
  flags |= held_flags_;
  held_flags_ = 0;
  const marg::Quat q = tare_on_ ? marg::Quat(marg::quat_mul<float>(tare_, agof_.orientation()))
                                : agof_.orientation();
  const float qa[4] = {q[0], q[1], q[2], q[3]};
  const std::int64_t t = t_us - time_origin_us_;
  // Sized for the larger of the two forms; both are assembled on the stack.
  static_assert(kMaxLine >= proto::kMaxWireBytes + 1u, "output buffer too small for a frame");
  std::uint8_t out[kMaxLine];
  std::size_t n = 0;
  if (config_.output.format == OutputFormat::Text) {
    n = format_line(reinterpret_cast<char*>(out), sizeof out, seq_, t, qa, flags);
  } else {
    proto::Frame f;
    f.node_id = config_.output.node_id;
    f.seq = seq_;
    f.t_us = static_cast<std::uint32_t>(static_cast<std::uint64_t>(t));  // wraps: see protocol.md
    proto::set_quat(f, qa);
    f.flags = flags;
    if (config_.output.raw_block) {
      f.blocks |= proto::block::kRaw;
      const drivers::Vec3f* v[3] = {&imu.acc_m_s2, &imu.gyr_rad_s, &mag.field_uT};
      std::int16_t* dst[3] = {f.acc, f.gyr, f.mag};
      const float lsb[3] = {proto::kAccLsb_m_s2, proto::kGyroLsb_rad_s, proto::kMagLsb_uT};
      for (int k = 0; k < 3; ++k) {
        dst[k][0] = proto::to_fixed(v[k]->x, lsb[k]);
        dst[k][1] = proto::to_fixed(v[k]->y, lsb[k]);
        dst[k][2] = proto::to_fixed(v[k]->z, lsb[k]);
      }
    }
    if (config_.output.bias_block) {
      f.blocks |= proto::block::kBias;
      const marg::Vec3 b = agof_.gyro_bias();
      for (int k = 0; k < 3; ++k)
        f.gyro_bias[k] = proto::to_fixed(cal_.gyro_bias_rad_s[k] + b[k], proto::kBiasLsb_rad_s);
    }
    if (need_delimiter_) out[n++] = 0u;  // a receiver mid-frame (or after our cut-off frame) resyncs here
    n += proto::encode(f, hal::Bytes(out + n, sizeof out - n));
  }
  ++seq_;  // a frame that fails to go out still uses its number: the gap shows downstream
  ++counters_.lines;
  const hal::Status s = sink_.write(hal::ConstBytes(out, n));
  if (s != hal::Status::Ok) {
    ++counters_.sink_errors;
    need_delimiter_ = true;  // part of it may be on the wire
  } else {
    counters_.bytes_sent += static_cast<std::uint32_t>(n);
    need_delimiter_ = false;
  }
  return s;
}

hal::Status Node::step() {
  const hal::Status s = step_sample();
  poll_commands();
  return s;
}

hal::Status Node::step_sample() {
  std::int64_t t_us = 0;
  std::uint32_t dropped = 0;
  std::uint32_t flags = sticky_flags_ | pending_flags_;
  const hal::Status w = drdy_.wait(config_.drdy_timeout_us, t_us, dropped);
  if (w == hal::Status::Ok) {
    ++counters_.drdy_edges;
    if (dropped > 0) {
      counters_.drdy_dropped += dropped;
      flags |= nflag::kMissedEdges;
    }
  } else {
    // No edge: poll the chip anyway (a lost interrupt must not lose the data), and count.
    ++counters_.drdy_timeouts;
    ++imu_fail_streak_;
    t_us = clock_.now_us();
    flags |= nflag::kDrdyTimeout;
  }

  drivers::ImuReading imu{};
  const hal::Status rs = imu_.read(imu);
  bool need_check = ++since_check_ >= config_.check_every;
  if (rs == hal::Status::NotReady) {
    ++counters_.imu_not_ready;
    if (w != hal::Status::Ok && imu_fail_streak_ >= config_.fail_limit) check_imu(false);
    if (need_check) {
      since_check_ = 0;
      check_imu(false);
      check_mag(false);
    }
    return w == hal::Status::Ok ? hal::Status::NotReady : hal::Status::Timeout;
  }
  const bool imu_ok = rs == hal::Status::Ok || rs == hal::Status::StuckData;
  bool imu_force = false;
  if (rs == hal::Status::StuckData) {
    ++counters_.stuck;
    flags |= nflag::kStuck;
    imu_force = true;
  }
  if (!imu_ok) {
    ++counters_.imu_read_errors;
    ++imu_fail_streak_;
    flags |= nflag::kImuReadFailed;
  } else {
    ++counters_.imu_samples;
    if (w == hal::Status::Ok) imu_fail_streak_ = 0;
  }

  bool mag_force = false;
  drivers::MagReading mag = last_mag_;
  mag.fresh = false;
  if (mag_up_) {
    drivers::MagReading m{};
    const hal::Status ms = mag_.read(m);
    if (ms == hal::Status::Ok || ms == hal::Status::StuckData) {
      mag = m;
      if (m.fresh) last_mag_ = m;
      mag_fail_streak_ = 0;
      if (ms == hal::Status::StuckData) {
        ++counters_.stuck;
        flags |= nflag::kStuck;
        mag_force = true;
      }
    } else {
      ++counters_.mag_read_errors;
      ++mag_fail_streak_;
      flags |= nflag::kMagReadFailed;
    }
  } else {
    flags |= nflag::kMagAbsent;
  }

  if (imu_ok) feed_calibration(t_us, imu, mag);
  if (imu_ok) {
    if (mag.fresh) ++counters_.mag_fresh;
    else ++counters_.mag_stale;
    marg::MargSample s;
    s.t_us = t_us;
    const drivers::Vec3f g = cal_.gyro(imu.gyr_rad_s);
    const drivers::Vec3f a = cal_.acc(imu.acc_m_s2);
    const drivers::Vec3f m = cal_.mag(mag.field_uT);
    s.gyr = marg::Vec3(g.x, g.y, g.z);
    s.acc = marg::Vec3(a.x, a.y, a.z);
    s.mag = marg::Vec3(m.x, m.y, m.z);
    s.mag_fresh = mag.fresh;
    const marg::UpdateStatus us = agof_.update(s);
    flags |= agof_.flags();
    if (!marg::advanced(us)) {
      ++counters_.filter_not_advanced;
      flags |= nflag::kNotAdvanced;
    }
  }
  if (!agof_.initialised()) flags |= nflag::kNotInitialised;
  pending_flags_ = 0;
  const hal::Status out = send(t_us, flags, imu, mag);

  // Recovery after the line is out, so the sample's latency does not pay for it.
  if (need_check || imu_force || imu_fail_streak_ >= config_.fail_limit) {
    check_imu(imu_force);
  }
  if (need_check || mag_force || mag_fail_streak_ >= config_.fail_limit) {
    check_mag(mag_force);
  }
  if (need_check) since_check_ = 0;
  return out;
}

}  // namespace app
