// Simulated node rig and recording run: see rig.hpp.
#include "rig.hpp"

#include <cinttypes>
#include <cstdio>
#include <cstdlib>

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
  return hal::Status::Ok;
}

bool run_recording(Rig& rig, const marg_host::Recording& rec, const std::vector<FaultSpec>& faults,
                   const app::NodeConfig& config, RunResult& out, std::string& err, hal::ByteSink* link) {
  out = RunResult{};
  for (const FaultSpec& f : faults) {
    if (rig.model(f.device) == nullptr) {
      err = "fault: no device '" + f.device + "' in chip set " + rig.chips();
      return false;
    }
  }
  LineSink lines([&](const std::string& line) {
    OutRow r;
    if (!parse_line(line, r)) {
      ++out.parse_errors;
      return;
    }
    out.rows.push_back(r);
  });
  FrameSink frames([&](const OutRow& r, const proto::Frame&) { out.rows.push_back(r); });
  hal::ByteSink& capture =
      config.output.format == app::OutputFormat::Text ? static_cast<hal::ByteSink&>(lines) : frames;
  TeeSink tee(capture, link != nullptr ? *link : capture);
  hal::ByteSink& sink = link != nullptr ? static_cast<hal::ByteSink&>(tee) : capture;
  app::Node node(*rig.imu, *rig.mag, *rig.drdy, rig.clock, sink, &rig.storage, config);
  ReplaySource replay(rig.clock, rec, *rig.imu_model, *rig.mag_model);
  replay.prime();
  for (const FaultSpec& f : faults)
    if (!f.relative) rig.model(f.device)->faults().add(f.fault);

  const hal::Status st = node.start();
  out.startup = node.startup();
  if (st != hal::Status::Ok) {
    err = std::string("node start-up failed: accelerometer/gyro ") + hal::to_string(st);
    out.counters = node.counters();
    out.bus_errors = node.bus_errors();
    return false;
  }
  // The recording starts on a whole millisecond after start-up, at kReplayOriginUs at the
  // earliest, so relative fault times mean "seconds into the recording".
  const std::int64_t now = rig.clock.now_us();
  const std::int64_t t0 = now < kReplayOriginUs ? kReplayOriginUs : (now / 1000 + 1) * 1000;
  node.set_time_origin(t0);
  for (const FaultSpec& f : faults) {
    if (!f.relative) continue;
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
  rig.clock.advance_to(t0);
  // Run until every row has been converted and the last edge served; each step moves the
  // clock (to the next event or by the data-ready timeout), so this always ends.
  while (!replay.done() || rig.drdy->pending()) {
    const hal::Status s = node.step();
    (void)s;  // every outcome is counted by the node
  }
  out.counters = node.counters();
  out.bus_errors = node.bus_errors();
  out.rows_played = replay.rows_played();
  out.frames = frames.counters();
  out.parse_errors += frames.counters().errors();
  for (const char* name : {"lsm6dsox", "lis3mdl", "icm20948", "ak09916"})
    if (RegisterModel* m = rig.model(name)) out.fault_hits += m->faults().total_hits();
  return true;
}

}  // namespace sim
