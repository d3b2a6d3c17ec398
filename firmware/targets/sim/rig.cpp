// Simulated node rig and recording run: see rig.hpp.
#include "rig.hpp"

#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <algorithm>
#include <optional>

#include "drivers/ak09916.hpp"
#include "drivers/icm20948.hpp"
#include "drivers/lis3mdl.hpp"
#include "drivers/lsm6dsox.hpp"
#include "sim/icm20948_model.hpp"
#include "sim/lis3mdl_model.hpp"
#include "sim/lsm6dsox_model.hpp"
#include "sim/replay_source.hpp"

namespace sim {

bool valid_chip_set(const std::string& chips) {
  return chips == "lsm6dsox+lis3mdl" || chips == "icm20948";
}

Rig::Rig(const std::string& chips) : chips_(chips) {
  if (chips == "icm20948") {
    auto icm = std::make_unique<Icm20948Model>(clock);
    auto ak = std::make_unique<Ak09916Model>(clock, *icm);
    bus.attach(drivers::icm20948::kAddrAd0Low, *icm);
    bus.attach(drivers::ak09916::kAddr, *ak);
    imu = std::make_unique<drivers::Icm20948>(bus, clock, drivers::icm20948::kAddrAd0Low);
    mag = std::make_unique<drivers::Ak09916>(bus, clock);
    drdy = std::make_unique<SimDataReady>(clock, icm->data_ready_line());
    imu_model = icm.get();
    mag_model = ak.get();
    names_ = {"icm20948", "ak09916"};
    models_.push_back(std::move(icm));
    models_.push_back(std::move(ak));
  } else {
    auto lsm = std::make_unique<Lsm6dsoxModel>(clock);
    auto lis = std::make_unique<Lis3mdlModel>(clock);
    bus.attach(drivers::lsm6dsox::kAddrSa0Low, *lsm);
    bus.attach(drivers::lis3mdl::kAddrSa1Low, *lis);
    imu = std::make_unique<drivers::Lsm6dsox>(bus, clock, drivers::lsm6dsox::kAddrSa0Low);
    mag = std::make_unique<drivers::Lis3mdl>(bus, clock, drivers::lis3mdl::kAddrSa1Low);
    drdy = std::make_unique<SimDataReady>(clock, lsm->data_ready_line());
    imu_model = lsm.get();
    mag_model = lis.get();
    names_ = {"lsm6dsox", "lis3mdl"};
    models_.push_back(std::move(lsm));
    models_.push_back(std::move(lis));
  }
}

void Rig::set_chip_errors(const ChipErrors& e) {
  if (raw_imu_ == nullptr) {
    raw_imu_ = imu_model;
    raw_mag_ = mag_model;
  }
  errors_ = e;
  errored_imu_ = std::make_unique<ErroredImu>(*raw_imu_, errors_);
  errored_mag_ = std::make_unique<ErroredMag>(*raw_mag_, errors_);
  imu_model = errored_imu_.get();
  mag_model = errored_mag_.get();
}

Rig::~Rig() {
  // Drivers before models (they hold references to the bus only; order is for clarity).
  imu.reset();
  mag.reset();
  drdy.reset();
}

RegisterModel* Rig::model(const std::string& device) {
  for (std::size_t i = 0; i < names_.size(); ++i)
    if (names_[i] == device) return models_[i].get();
  return nullptr;
}

bool parse_line(const std::string& line, OutRow& row) {
  unsigned long seq = 0;
  long long t = 0;
  unsigned long flags = 0;
  double q[4];
  char tail = 0;
  const int n = std::sscanf(line.c_str(), "%lu,%lld,%lf,%lf,%lf,%lf,%lx%c", &seq, &t, &q[0], &q[1],
                            &q[2], &q[3], &flags, &tail);
  if (n != 7) return false;
  row.seq = static_cast<std::uint32_t>(seq);
  row.t_us = t;
  for (int i = 0; i < 4; ++i) row.q[i] = q[i];
  row.flags = static_cast<std::uint32_t>(flags);
  return true;
}

hal::Status FrameSink::write(hal::ConstBytes data) {
  dec_.feed(data, [&](const proto::Frame& f) {
    t_ext_ = have_t_ ? t_ext_ + static_cast<std::int32_t>(f.t_us - last_t_) : static_cast<std::int64_t>(f.t_us);
    have_t_ = true;
    last_t_ = f.t_us;
    OutRow r;
    r.seq = f.seq;
    r.t_us = t_ext_;
    for (int i = 0; i < 4; ++i) r.q[i] = static_cast<double>(f.q[i]) / static_cast<double>(proto::kQuatOne);
    r.flags = f.flags;
    cb_(r, f);
  });
  proto::Reply reply;
  // A reply ends its chunk, so it is always the last event of a write that holds it.
  if (dec_.take_reply(reply) && rcb_) rcb_(reply);
  return hal::Status::Ok;
}

bool load_command_script(const std::string& path, std::vector<ScriptCommand>& out, std::string& err) {
  std::ifstream f(path);
  if (!f) {
    err = path + ": cannot open";
    return false;
  }
  out.clear();
  std::string line;
  int no = 0;
  std::int64_t last = 0;
  while (std::getline(f, line)) {
    ++no;
    const std::string where = path + ":" + std::to_string(no) + ": ";
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    while (!line.empty() && (line.back() == ' ' || line.back() == '\t' || line.back() == '\r')) line.pop_back();
    std::size_t i = line.find_first_not_of(" \t");
    if (i == std::string::npos) continue;
    const char* start = line.c_str() + i;
    char* end = nullptr;
    const double t = std::strtod(start, &end);
    if (end == start || (*end != ' ' && *end != '\t')) {
      err = where + "expected '<seconds> <command>'";
      return false;
    }
    if (!(t >= 0.0 && t < 1e6)) {
      err = where + "time must be 0..1e6 s";
      return false;
    }
    const auto t_us = static_cast<std::int64_t>(t * 1e6 + 0.5);
    if (t_us < last) {
      err = where + "times must not go back";
      return false;
    }
    last = t_us;
    std::string cmd = line.substr(static_cast<std::size_t>(end - line.c_str()));
    cmd.erase(0, cmd.find_first_not_of(" \t"));
    if (cmd.empty()) {
      err = where + "no command after the time";
      return false;
    }
    if (cmd.size() > proto::kMaxCommandText) {
      err = where + "command longer than " + std::to_string(proto::kMaxCommandText) + " characters";
      return false;
    }
    out.push_back({t_us, cmd, no});
  }
  return true;
}

hal::Status ScriptSource::read(hal::Bytes out, std::size_t& n) {
  n = 0;
  const std::int64_t now = clock_.now_us() - t0_;
  while (next_ < cmds_.size() && cmds_[next_].t_us <= now && pos_ == bytes_.size()) {
    const ScriptCommand& c = cmds_[next_++];
    bytes_.clear();
    pos_ = 0;
    const auto id = static_cast<std::uint16_t>(c.line);
    if (text_) {
      const std::string l = std::to_string(id) + " " + c.text + "\n";
      bytes_.assign(l.begin(), l.end());
    } else {
      std::uint8_t buf[proto::kMaxCommandWire];
      const std::size_t m = proto::encode_command(id, c.text.data(), c.text.size(), hal::Bytes(buf, sizeof buf));
      bytes_.assign(buf, buf + m);
    }
  }
  while (pos_ < bytes_.size() && n < out.size()) out[n++] = bytes_[pos_++];
  return hal::Status::Ok;
}

hal::Status ChainSource::read(hal::Bytes out, std::size_t& n) {
  n = 0;
  hal::Status s = hal::Status::Ok;
  if (a_ != nullptr) s = a_->read(out, n);
  if (n > 0 || b_ == nullptr) return s;
  return b_->read(out, n);
}

bool run_recording(Rig& rig, const marg_host::Recording& rec, const std::vector<FaultSpec>& faults,
                   const app::NodeConfig& config, RunResult& out, std::string& err, hal::ByteSink* link,
                   hal::ByteSource* downlink, ScriptSource* script) {
  out = RunResult{};
  struct StallWindow {
    std::int64_t from_us, to_us;  // absolute once the recording starts
    bool relative;
  };
  std::vector<StallWindow> stalls;
  for (const FaultSpec& f : faults) {
    if (f.fault.kind == FaultKind::Stall) {
      stalls.push_back({f.fault.from_us, f.fault.to_us, f.relative});
      continue;
    }
    if (rig.model(f.device) == nullptr) {
      err = "fault: no device '" + f.device + "' in chip set " + rig.chips();
      return false;
    }
  }
  std::int64_t t0 = 0;
  auto on_reply = [&](const proto::Reply& reply) { out.replies.push_back({rig.clock.now_us() - t0, reply}); };
  LineSink lines([&](const std::string& line) {
    proto::Reply reply;
    if (proto::parse_reply_line(line.data(), line.size(), reply)) {
      on_reply(reply);
      return;
    }
    OutRow r;
    if (!parse_line(line, r)) {
      ++out.parse_errors;
      return;
    }
    out.rows.push_back(r);
  });
  FrameSink frames([&](const OutRow& r, const proto::Frame&) { out.rows.push_back(r); }, on_reply);
  hal::ByteSink& capture =
      config.output.format == app::OutputFormat::Text ? static_cast<hal::ByteSink&>(lines) : frames;
  TeeSink tee(capture, link != nullptr ? *link : capture);
  hal::ByteSink& sink = link != nullptr ? static_cast<hal::ByteSink&>(tee) : capture;
  std::optional<app::Node> node_box;
  node_box.emplace(*rig.imu, *rig.mag, *rig.drdy, rig.clock, sink, &rig.storage, config);
  app::Node* node_p = &*node_box;
  app::Node& node = *node_p;
  ReplaySource replay(rig.clock, rec, *rig.imu_model, *rig.mag_model);
  replay.prime();
  for (const FaultSpec& f : faults)
    if (!f.relative && f.fault.kind != FaultKind::Stall) rig.model(f.device)->faults().add(f.fault);

  const hal::Status st = node.start();
  out.startup = node.startup();
  if (st != hal::Status::Ok) {
    err = out.startup.filter == hal::Status::Unsupported
              ? std::string("node start-up refused: ") + out.startup.filter_refusal
              : std::string("node start-up failed: accelerometer/gyro ") + hal::to_string(st);
    out.counters = node.counters();
    out.bus_errors = node.bus_errors();
    return false;
  }
  // The recording starts on a whole millisecond after start-up, at kReplayOriginUs at the
  // earliest, so relative fault times mean "seconds into the recording".
  const std::int64_t now = rig.clock.now_us();
  t0 = now < kReplayOriginUs ? kReplayOriginUs : (now / 1000 + 1) * 1000;
  node.set_time_origin(t0 - rig.time_offset_us);
  if (rig.on_recording_start) rig.on_recording_start(t0);
  node.set_downlink(downlink);
  if (script != nullptr) script->set_origin(t0);
  for (const FaultSpec& f : faults) {
    if (!f.relative || f.fault.kind == FaultKind::Stall) continue;
    Fault g = f.fault;
    g.from_us += t0;
    if (g.to_us != kNever) g.to_us += t0;
    rig.model(f.device)->faults().add(g);
  }
  replay.start(t0);
  out.t0_us = t0;
  // Conversions the free-running chips made between start-up and the recording start are
  // not part of the recording: drop their edges and let the first row be the first sample.
  rig.imu_model->data_ready_line().clear();
  rig.imu_model->discard_buffered();
  rig.clock.advance_to(t0);
  for (StallWindow& w : stalls) {
    if (!w.relative) continue;
    w.from_us += t0;
    w.to_us += t0;
  }
  std::sort(stalls.begin(), stalls.end(), [](const StallWindow& a, const StallWindow& b) { return a.from_us < b.from_us; });
  std::size_t next_stall = 0;
  // Run until every row has been converted and the last edge served; each step moves the
  // clock (to the next event or by the data-ready timeout), so this always ends.
  while (!replay.done() || rig.drdy->pending()) {
    // A stall: the node is not run until its end; the chips go on converting meanwhile.
    while (next_stall < stalls.size() && stalls[next_stall].from_us <= rig.clock.now_us()) {
      if (stalls[next_stall].to_us > rig.clock.now_us()) {
        rig.clock.advance_to(stalls[next_stall].to_us);
        ++out.stalls;
      }
      ++next_stall;
    }
    const hal::Status s = node_p->step();
    (void)s;  // every outcome is counted by the node
    if (node_p->reboot_requested()) {
      // A reboot: RAM state is gone (settings set by command too), storage stays.
      ++out.reboots;
      node_box.emplace(*rig.imu, *rig.mag, *rig.drdy, rig.clock, sink, &rig.storage, config);
      node_p = &*node_box;
      const hal::Status st2 = node_p->start();
      (void)st2;  // a failed restart shows in the counters and flags of what follows
      node_p->set_time_origin(t0 - rig.time_offset_us);
      node_p->set_downlink(downlink);
    }
  }
  out.counters = node_p->counters();
  out.commands = node_p->command_counters();
  out.bus_errors = node_p->bus_errors();
  out.rows_played = replay.rows_played();
  out.frames = frames.counters();
  out.parse_errors += frames.counters().errors();
  for (const char* name : {"lsm6dsox", "lis3mdl", "icm20948", "ak09916"})
    if (RegisterModel* m = rig.model(name)) out.fault_hits += m->faults().total_hits();
  return true;
}

}  // namespace sim
