// Node application: see node.hpp.
#include "app/node.hpp"

#include <limits>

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
  {
    NodeFilter probe(config_.filter);
    if (!probe.valid()) {
      report_.filter = hal::Status::Unsupported;
      report_.filter_refusal = probe.refusal();
      return report_.filter;
    }
  }
  fifo_on_ = false;
  fifo_have_last_ = false;
  fifo_period_us_ = 0.0f;
  if (config_.fifo) {
    report_.fifo = imu_.set_fifo(true);
    fifo_on_ = report_.fifo == hal::Status::Ok;
  }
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
  if (!agof_.valid()) {  // the chips' ranges themselves outside the core's formats
    report_.filter = hal::Status::Unsupported;
    report_.filter_refusal = agof_.refusal();
    return report_.filter;
  }
  report_.filter = hal::Status::Ok;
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
  step_fit();
  poll_commands();
  return s;
}

hal::Status Node::wait_edge(std::int64_t& t_us, std::uint32_t& flags) {
  std::uint32_t dropped = 0;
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
  return w;
}

drivers::MagReading Node::read_mag(std::uint32_t& flags, bool& mag_force) {
  drivers::MagReading mag = last_mag_;
  mag.fresh = false;
  if (mag_up_) {
    drivers::MagReading m{};
    const hal::Status ms = mag_.read(m);
    if (ms == hal::Status::Ok || ms == hal::Status::StuckData) {
      mag = m;
      if (m.fresh && m.overflow) {
        ++counters_.mag_overflow;
        flags |= nflag::kSaturated;
      }
      // An overrun conversion is the newest complete set (the chip overwrote the older one
      // with it): flagged and counted, and used.
      if (m.fresh && m.overrun) {
        ++counters_.mag_overrun;
        flags |= nflag::kMagOverrun;
      }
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
  return mag;
}

hal::Status Node::feed(std::int64_t t_us, std::uint32_t flags, const drivers::ImuReading& imu, bool imu_ok,
                       const drivers::MagReading& mag) {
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
    // A clipped reading goes to the filter as NaN, the cores' "invalid channel" (both cores
    // flag and skip it); saturation is decided on the chip's counts, before calibration.
    constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
    if (imu.acc_saturated) {
      ++counters_.acc_saturated;
      flags |= nflag::kSaturated;
      s.acc = marg::Vec3(kNaN, kNaN, kNaN);
    }
    if (imu.gyro_saturated) {
      ++counters_.gyro_saturated;
      flags |= nflag::kSaturated | marg::flag::kGyroSaturated;
    }
    if (mag.overflow) s.mag = marg::Vec3(kNaN, kNaN, kNaN);  // fresh or its stale copy
    const marg::UpdateStatus us = agof_.update(s);
    flags |= agof_.flags();
    if (!marg::advanced(us)) {
      ++counters_.filter_not_advanced;
      flags |= nflag::kNotAdvanced;
    }
  }
  if (!agof_.initialised()) flags |= nflag::kNotInitialised;
  pending_flags_ = 0;
  return send(t_us, flags, imu, mag);
}

hal::Status Node::step_sample() {
  if (fifo_on_) return step_fifo();
  std::int64_t t_us = 0;
  std::uint32_t flags = sticky_flags_ | pending_flags_;
  const hal::Status w = wait_edge(t_us, flags);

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
  const drivers::MagReading mag = read_mag(flags, mag_force);
  const hal::Status out = feed(t_us, flags, imu, imu_ok, mag);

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

// Not inlined into step_sample: the batch (about 0.9 KiB) then takes stack only on this path.
[[gnu::noinline]] hal::Status Node::step_fifo() {
  std::int64_t t_edge = 0;
  std::uint32_t flags = sticky_flags_ | pending_flags_;
  const hal::Status w = wait_edge(t_edge, flags);
  bool need_check = ++since_check_ >= config_.check_every;
  bool imu_force = false, mag_force = false;
  hal::Status out = hal::Status::Ok;
  hal::Status rs = hal::Status::Ok;
  std::uint32_t fed_or_sent = 0;  // samples of this step that went out as frames
  std::uint32_t total = 0;        // samples read in this step
  std::uint32_t first_pending = 0;
  bool overflow = false;
  std::int64_t step_base_t = fifo_last_t_us_;  // the last sample fed before this step
  // Samples come oldest first, at most FifoBatch::kMax per call; the batch lives on the
  // stack of this path only (the one-sample path does not pay for it).
  drivers::FifoBatch batch;
  for (std::uint32_t call = 0; call < kMaxFifoCallsPerStep; ++call) {
    rs = imu_.read_fifo(batch);
    if (call == 0) first_pending = batch.pending;
    overflow = overflow || batch.overflow;
    if (batch.first_after_init) fifo_have_last_ = false;  // re-initialised: no continuity
    if (batch.n > 0) ++counters_.fifo_reads;
    for (std::size_t i = 0; i < batch.n; ++i) {
      const drivers::FifoSample& fs = batch.s[i];
      const bool newest = !batch.more && i + 1 == batch.n && rs == hal::Status::Ok;
      ++total;
      std::uint32_t f = flags;
      // Its time: the edge's for the newest of a one-sample step (as the one-sample path);
      // else the chip's time stamp after the last sample fed, or spaced between that one
      // and the edge (chips without time stamps).
      std::int64_t t = t_edge;
      const float p = fifo_period_us_ > 0.0f ? fifo_period_us_ : imu_.nominal_period_us();
      std::uint32_t lost = 0;
      if (!fifo_have_last_ && first_pending > total && p > 0.0f) {
        // No earlier sample to follow (start, re-initialisation): the step's samples end at
        // the edge, spaced by the period.
        const std::int64_t span = static_cast<std::int64_t>(static_cast<double>(p) * first_pending + 0.5);
        step_base_t = t_edge - span;
        t = step_base_t + span * static_cast<std::int64_t>(total) / static_cast<std::int64_t>(first_pending);
      } else if (fifo_have_last_) {
        if (batch.has_chip_time) {
          const std::int64_t dt = fs.chip_time_us - fifo_last_chip_us_;
          if (dt <= 0) {
            ++counters_.fifo_duplicates;  // not newer than the last one fed: never fed twice
            continue;
          }
          if (!(newest && first_pending <= 1 && total == 1)) t = fifo_last_t_us_ + dt;
          if (p > 0.0f) {
            const auto k = static_cast<std::int64_t>(static_cast<double>(dt) / static_cast<double>(p) + 0.5);
            if (k >= 2) lost = static_cast<std::uint32_t>(k - 1);
          }
        } else if (!(newest && total == 1)) {
          if (!overflow && first_pending > 0) {
            // Nothing lost: the step's samples are spread evenly up to the edge.
            t = step_base_t + (t_edge - step_base_t) * static_cast<std::int64_t>(total) /
                                  static_cast<std::int64_t>(first_pending > total ? first_pending : total);
          } else {
            t = step_base_t + static_cast<std::int64_t>(static_cast<double>(p) * total + 0.5);
          }
        }
      }
      if (lost > 0) {
        counters_.fifo_lost += lost;
        ++counters_.fifo_gaps;
        f |= nflag::kGap;
      }
      if (fifo_have_last_ && lost == 0 && t > fifo_last_t_us_) fifo_period_us_ = static_cast<float>(t - fifo_last_t_us_);
      fifo_have_last_ = true;
      fifo_last_t_us_ = t;
      fifo_last_chip_us_ = fs.chip_time_us;
      if (!newest) ++counters_.fifo_backlog;
      bool ok = true;
      if (fs.stuck) {
        // Stuck output: flagged and sent with q held, never fed; the chip is checked.
        ++counters_.stuck;
        ++counters_.fifo_stuck_dropped;
        f |= nflag::kStuck;
        imu_force = true;
        ok = false;
      } else {
        ++counters_.imu_samples;
      }
      // The magnetometer is read once per step, with the newest sample; older ones carry
      // its last conversion as stale.
      drivers::MagReading mag = last_mag_;
      mag.fresh = false;
      if (newest) mag = read_mag(f, mag_force);
      else if (!mag_up_) f |= nflag::kMagAbsent;
      const hal::Status o = feed(t, f, fs.r, ok, mag);
      if (o != hal::Status::Ok) out = o;
      flags &= ~kEventFlags;  // the step's events go out once, on its first frame
      ++fed_or_sent;
    }
    if (rs != hal::Status::Ok || !batch.more) break;
  }
  if (overflow && !batch.has_chip_time && fifo_have_last_ && w == hal::Status::Ok) {
    // No chip time (ICM-20948): the FIFO kept the oldest samples (snapshot mode); the ones
    // after them up to this edge are lost. Counted here, flagged on the next frame.
    const float p = fifo_period_us_ > 0.0f ? fifo_period_us_ : imu_.nominal_period_us();
    if (p > 0.0f && t_edge > fifo_last_t_us_) {
      const auto k = static_cast<std::int64_t>(static_cast<double>(t_edge - fifo_last_t_us_) / static_cast<double>(p) + 0.5);
      if (k >= 1) {
        counters_.fifo_lost += static_cast<std::uint32_t>(k);
        ++counters_.fifo_gaps;
        pending_flags_ |= nflag::kGap;
        fifo_last_t_us_ = t_edge;  // the next sample follows the lost one of this edge
      }
    }
  }
  // Samples left for the next step (the per-step bound was reached) are read then.
  if (fed_or_sent > 0 && (rs == hal::Status::Ok || rs == hal::Status::NotReady)) {
    if (w == hal::Status::Ok) imu_fail_streak_ = 0;
  } else if (rs == hal::Status::NotReady) {
    ++counters_.imu_not_ready;
    if (w != hal::Status::Ok && imu_fail_streak_ >= config_.fail_limit) check_imu(false);
    if (need_check) {
      since_check_ = 0;
      check_imu(false);
      check_mag(false);
    }
    return w == hal::Status::Ok ? hal::Status::NotReady : hal::Status::Timeout;
  }
  if (rs != hal::Status::Ok && rs != hal::Status::NotReady) {
    // A read that failed (before or after some samples): counted; with no sample a frame says so.
    ++counters_.imu_read_errors;
    ++imu_fail_streak_;
    if (fed_or_sent == 0) {
      bool mf = false;
      flags |= nflag::kImuReadFailed;
      const drivers::MagReading mag = read_mag(flags, mf);
      mag_force = mag_force || mf;
      out = feed(t_edge, flags, drivers::ImuReading{}, false, mag);
    } else {
      pending_flags_ |= nflag::kImuReadFailed;
    }
  }
  if (need_check || imu_force || imu_fail_streak_ >= config_.fail_limit) check_imu(imu_force);
  if (need_check || mag_force || mag_fail_streak_ >= config_.fail_limit) check_mag(mag_force);
  if (need_check) since_check_ = 0;
  return out;
}

}  // namespace app
