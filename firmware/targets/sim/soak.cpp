// marg-soak: the firmware on the simulation HAL (the node-sim assembly: chip models, real
// drivers, node application, AGOF core) for hours of simulated time at 1 kHz, with a random
// fault every few minutes, checking as it goes. tools/soak runs it (24 h by default) and
// reports the wall time; ctest runs 10 simulated minutes (label soak).
//
// The motion is a known 60 s loop (a scenario with exact truth: rest, a two-axis swing, turns
// about z and y and back, rest; it ends where it starts), generated once at 1 kHz and played
// again and again, so the error against the truth can be measured at any hour.
// Faults (one every --fault-every seconds on average, never in the first and last --clean
// seconds): I2C NACK / timeout / bus-error bursts, spontaneous chip resets, stuck output
// registers, a wrong identity read, lost data-ready edges (sim/fault.hpp, given in node-sim's
// --fault syntax) on either chip; magnetic disturbances (a field added in the earth frame);
// stalls (the loop does not serve the node for up to 300 ms while the chips go on converting).
// Checks (exit status 1 when one fails, each printed):
//   - no NaN: after initialisation every frame carries a unit quaternion; the filter state
//     is finite at every report;
//   - no stall: the run ends, every row was converted, no gap between frames above 1 s;
//   - counters add up: frames decoded = frames sent = IMU reads (good + failed), steps =
//     edges + time-outs = reads + not-ready, fresh + stale magnetometer = good IMU reads,
//     edges served + dropped ≤ conversions, bus errors = bus-fault hits, no frame lost,
//     rows without a sample ≤ the rows inside fault windows;
//   - accuracy: the RMS error over the last clean window is at most max(1.5 × first, first +
//     0.5°), and both are below 5°;
//   - memory: resident set at the end no more than 1 MiB above the resident set at the first
//     report (reports every --report seconds of simulated time, peak RSS with them).
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "marg/conventions.hpp"
#include "marg_scenario/scenario.hpp"
#include "rig.hpp"

namespace {

// The known motion: 60 s, back to the start orientation at rest.
const char* const kLoopSpec =
    "name soak-loop\n"
    "rate 1000\n"
    "mag_rate 100\n"
    "duration 60\n"
    "errors calibrated\n"
    "start 5 -3 20\n"
    "hold 5\n"
    "swing 20 0.5 2 x 30 0 y 20 90\n"
    "turn 3 z 90\n"
    "hold 2\n"
    "turn 2 y 45\n"
    "hold 3\n"
    "turn 2 y -45\n"
    "turn 3 z -90\n"
    "hold 20\n";

constexpr std::int64_t kLoopUs = 60000000;
constexpr std::int64_t kRowUs = 1000;
constexpr double kPi = 3.14159265358979323846;

struct Options {
  double sim_s = 600.0;
  double fault_every_s = 180.0;
  double clean_s = 300.0;
  double report_s = 3600.0;
  double settle_s = 60.0;  // start of the first error window (after convergence)
  std::uint64_t seed = 1;
  std::string chips = "lsm6dsox+lis3mdl";
  std::string kinds = "all";
  bool verbose = false;
};

struct MagEvent {
  std::int64_t from_us = 0, to_us = 0;  // relative to the recording start
  marg::Vec3T<double> field_earth_uT = marg::Vec3T<double>::Zero();
};

struct Stall {
  std::int64_t at_us = 0, len_us = 0;  // relative
};

/// Plays the loop rows again and again into the chip models (external timing, as
/// ReplaySource), adding the magnetic disturbances of the schedule.
class LoopSource final : public sim::Timed {
 public:
  LoopSource(sim::VirtualClock& clock, const marg_scenario::Generated& g, std::int64_t total_rows,
             sim::ImuModel& imu, sim::MagModel& mag, const std::vector<MagEvent>& mags)
      : clock_(clock), g_(g), total_(total_rows), imu_(imu), mag_(mag), mags_(mags) {
    clock_.add(*this);
  }
  ~LoopSource() override { clock_.remove(*this); }
  LoopSource(const LoopSource&) = delete;
  LoopSource& operator=(const LoopSource&) = delete;

  void prime() {
    imu_.set_motion(v(g_.rows[0].gyr), v(g_.rows[0].acc));
    mag_.set_field(v(g_.rows[0].mag));
  }
  void start(std::int64_t t0) {
    t0_ = t0;
    started_ = true;
    imu_.set_external_timing(true);
    mag_.set_external_timing(true);
  }
  [[nodiscard]] bool done() const { return started_ && n_ >= total_; }
  [[nodiscard]] std::int64_t played() const { return n_; }
  [[nodiscard]] std::int64_t next_event_us() const override {
    return started_ && n_ < total_ ? t0_ + n_ * kRowUs : sim::kNever;
  }
  void run_event(std::int64_t) override {
    const std::size_t i = static_cast<std::size_t>(n_ % rows_per_loop());
    const std::int64_t t_rel = n_ * kRowUs;
    const marg_host::RecordingRow& row = g_.rows[i];
    if (row.mag_new == 1) {
      marg::Vec3T<double> m = row.mag;
      while (next_mag_ < mags_.size() && mags_[next_mag_].to_us <= t_rel) ++next_mag_;
      if (next_mag_ < mags_.size() && mags_[next_mag_].from_us <= t_rel)
        m += marg::rotate_to_sensor<double>(row.truth, mags_[next_mag_].field_earth_uT);
      mag_.set_field(v(m));
      mag_.external_sample();
    }
    imu_.set_motion(v(row.gyr), v(row.acc));
    imu_.external_sample();
    ++n_;
  }
  [[nodiscard]] std::int64_t rows_per_loop() const { return kLoopUs / kRowUs; }

 private:
  static sim::Vec3d v(const marg::Vec3T<double>& a) { return {a[0], a[1], a[2]}; }
  sim::VirtualClock& clock_;
  const marg_scenario::Generated& g_;
  std::int64_t total_;
  sim::ImuModel& imu_;
  sim::MagModel& mag_;
  const std::vector<MagEvent>& mags_;
  std::size_t next_mag_ = 0;
  std::int64_t t0_ = 0;
  std::int64_t n_ = 0;
  bool started_ = false;
};

long rss_kib() {
  FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return -1;
  long pages = 0, resident = 0;
  const int n = std::fscanf(f, "%ld %ld", &pages, &resident);
  std::fclose(f);
  return n == 2 ? resident * (sysconf(_SC_PAGESIZE) / 1024) : -1;
}

long peak_rss_kib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

struct ErrWindow {
  double sum2 = 0.0, max = 0.0;
  std::uint64_t n = 0;
  void add(double e) {
    sum2 += e * e;
    max = std::max(max, e);
    ++n;
  }
  [[nodiscard]] double rms() const { return n > 0 ? std::sqrt(sum2 / static_cast<double>(n)) : NAN; }
};

int usage() {
  std::fprintf(stderr,
               "usage: marg-soak [--hours H | --minutes M] [--fault-every S] [--clean S] [--report S]\n"
               "                 [--seed N] [--chips lsm6dsox+lis3mdl|icm20948] [--kinds K,K,...] [--verbose]\n"
               "  simulated time (default 10 min) at 1 kHz over a known 60 s motion loop, a random\n"
               "  fault every S s on average (default 180), none in the first/last --clean s (300);\n"
               "  a report line every --report s of simulated time (3600). Exit 1 if a check fails.\n"
               "  --kinds: the fault kinds drawn (default all): nack timeout buserror reset stuck\n"
               "  wrongid nodrdy magnet stall\n");
  return 2;
}

bool parse_num(const char* s, double& v) {
  char* end = nullptr;
  v = std::strtod(s, &end);
  return end != s && *end == '\0' && std::isfinite(v) && v >= 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    double x = 0;
    if ((a == "--hours" || a == "--minutes") && has && parse_num(argv[i + 1], x)) {
      o.sim_s = x * (a == "--hours" ? 3600.0 : 60.0);
      ++i;
    } else if (a == "--fault-every" && has && parse_num(argv[i + 1], x) && x > 0) {
      o.fault_every_s = x;
      ++i;
    } else if (a == "--clean" && has && parse_num(argv[i + 1], x)) {
      o.clean_s = x;
      ++i;
    } else if (a == "--report" && has && parse_num(argv[i + 1], x) && x > 0) {
      o.report_s = x;
      ++i;
    } else if (a == "--seed" && has && parse_num(argv[i + 1], x)) {
      o.seed = static_cast<std::uint64_t>(x);
      ++i;
    } else if (a == "--chips" && has && sim::valid_chip_set(argv[i + 1])) {
      o.chips = argv[++i];
    } else if (a == "--kinds" && has) {
      o.kinds = argv[++i];
    } else if (a == "--verbose") {
      o.verbose = true;
    } else {
      return usage();
    }
  }
  if (o.sim_s < 2.0 * o.clean_s + 60.0 || o.clean_s < o.settle_s + 60.0) {
    std::fprintf(stderr, "marg-soak: need --clean ≥ %.0f s and a run of at least 2 × clean + 60 s\n",
                 o.settle_s + 60.0);
    return 2;
  }
  const auto wall0 = std::chrono::steady_clock::now();
  const auto wall_s = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  };

  // The motion loop.
  marg_scenario::ScenarioSpec spec;
  marg_scenario::Generated g;
  std::string err;
  if (!marg_scenario::parse_scenario_spec(kLoopSpec, spec, &err) ||
      !marg_scenario::generate(spec, o.seed, g, &err)) {
    std::fprintf(stderr, "marg-soak: motion loop: %s\n", err.c_str());
    return 1;
  }
  g.rows.resize(static_cast<std::size_t>(kLoopUs / kRowUs));  // drop the closing row (t = 60 s)
  const std::int64_t total_rows = static_cast<std::int64_t>(std::llround(o.sim_s * 1000.0));
  const std::int64_t total_us = total_rows * kRowUs;

  // The fault schedule.
  sim::Rig rig(o.chips);
  const bool icm = o.chips == "icm20948";
  const char* imu_dev = icm ? "icm20948" : "lsm6dsox";
  const char* mag_dev = icm ? "ak09916" : "lis3mdl";
  std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ull + 7);
  const auto uni = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  std::vector<sim::FaultSpec> bus_faults;  // relative times
  std::vector<MagEvent> mags;
  std::vector<Stall> stalls;
  std::vector<std::string> schedule;
  double affected_s = 0.0;  // time inside fault windows (bounds the samples that may be lost)
  enum Kind { Nack, Timeout, BusError, Reset, Stuck, WrongId, NoDrdy, Magnet, StallK, kKinds };
  static const char* const kKindName[kKinds] = {"nack", "timeout", "buserror", "reset", "stuck",
                                                "wrongid", "nodrdy", "magnet", "stall"};
  std::uint32_t kind_count[kKinds] = {};
  std::vector<Kind> drawn;
  for (int k = 0; k < kKinds; ++k) {
    const std::string name = kKindName[k];
    if (o.kinds == "all" || ("," + o.kinds + ",").find("," + name + ",") != std::string::npos)
      drawn.push_back(static_cast<Kind>(k));
  }
  if (drawn.empty()) {
    std::fprintf(stderr, "marg-soak: --kinds names none of the fault kinds\n");
    return 2;
  }
  struct Event {
    Kind kind;
    std::int64_t from_us, to_us;  // relative; to: the end of its window
    double peak_deg = 0.0;        // largest error from its start to the next event
    std::int64_t back_us = -1;    // first time after to_us with the error within 2° again
  };
  std::vector<Event> events;
  for (double t = o.clean_s + uni(0.0, o.fault_every_s);; t += uni(0.5, 1.5) * o.fault_every_s) {
    const double t_ms = std::floor(t * 1000.0) + uni(0.0, 1.0);  // not on the row grid
    const double ts = t_ms / 1000.0;
    if (ts > o.sim_s - o.clean_s - 40.0) break;
    const Kind k = drawn[static_cast<std::size_t>(
        std::uniform_int_distribution<int>(0, static_cast<int>(drawn.size()) - 1)(rng))];
    const bool on_imu = uni(0.0, 1.0) < 0.5;
    const char* dev = on_imu ? imu_dev : mag_dev;
    char text[160];
    text[0] = '\0';
    double window = 0.0;
    switch (k) {
      case Nack:
      case Timeout:
      case BusError: {
        const int count = static_cast<int>(uni(1.0, 200.0));
        std::snprintf(text, sizeof text, "%s:%s@from=%.6fs,count=%d", dev, kKindName[k], ts, count);
        window = 1.0;  // a burst ends within a few samples; recovery within a second
        break;
      }
      case Reset:
        std::snprintf(text, sizeof text, "%s:reset@from=%.6fs", dev, ts);
        window = 2.0;
        break;
      case Stuck:
        window = uni(0.2, 5.0);
        std::snprintf(text, sizeof text, "%s:stuck@from=%.6fs,for=%.3fs", dev, ts, window);
        window += 1.0;
        break;
      case WrongId:
        window = uni(0.1, 2.0);
        std::snprintf(text, sizeof text, "%s:wrongid@from=%.6fs,for=%.3fs", dev, ts, window);
        window += 1.0;
        break;
      case NoDrdy:
        window = uni(0.05, 2.0);
        std::snprintf(text, sizeof text, "%s:nodrdy@from=%.6fs,for=%.3fs", imu_dev, ts, window);
        window += 1.0;
        break;
      case Magnet: {
        MagEvent m;
        m.from_us = static_cast<std::int64_t>(ts * 1e6);
        const double len = uni(2.0, 30.0);
        m.to_us = m.from_us + static_cast<std::int64_t>(len * 1e6);
        const double mag = uni(10.0, 100.0), az = uni(0.0, 2.0 * kPi), el = uni(-kPi / 2, kPi / 2);
        m.field_earth_uT = {mag * std::cos(el) * std::cos(az), mag * std::cos(el) * std::sin(az), mag * std::sin(el)};
        mags.push_back(m);
        std::snprintf(text, sizeof text, "magnet@from=%.6fs,for=%.3fs,field=%.1f,%.1f,%.1fuT", ts, len,
                      m.field_earth_uT[0], m.field_earth_uT[1], m.field_earth_uT[2]);
        window = 0.0;  // no sample is lost to a disturbance
        break;
      }
      case StallK: {
        Stall s;
        s.at_us = static_cast<std::int64_t>(ts * 1e6);
        s.len_us = static_cast<std::int64_t>(uni(20.0, 300.0) * 1000.0);
        stalls.push_back(s);
        std::snprintf(text, sizeof text, "stall@from=%.6fs,for=%.3fs", ts, static_cast<double>(s.len_us) * 1e-6);
        window = static_cast<double>(s.len_us) * 1e-6 + 0.1;
        break;
      }
      case kKinds: break;
    }
    if (k != Magnet && k != StallK) {
      sim::FaultSpec f;
      if (!sim::parse_fault_spec(text, f, err)) {
        std::fprintf(stderr, "marg-soak: internal: bad fault '%s': %s\n", text, err.c_str());
        return 1;
      }
      bus_faults.push_back(f);
    }
    ++kind_count[k];
    affected_s += window;
    schedule.emplace_back(text);
    const std::int64_t from_us = static_cast<std::int64_t>(ts * 1e6);
    events.push_back({k, from_us, k == Magnet ? mags.back().to_us : from_us + static_cast<std::int64_t>(window * 1e6)});
  }
  std::printf("soak: %.0f s simulated (%.2f h) at 1 kHz, chips %s, seed %" PRIu64 ", %zu faults:",
              o.sim_s, o.sim_s / 3600.0, o.chips.c_str(), o.seed, schedule.size());
  for (int k = 0; k < kKinds; ++k) std::printf(" %s %u", kKindName[k], kind_count[k]);
  std::printf("\n");
  if (o.verbose)
    for (const std::string& s : schedule) std::printf("  fault %s\n", s.c_str());

  // The node and its decoded output.
  app::NodeConfig config;
  std::int64_t t0 = 0;
  std::uint64_t frames = 0, nan_frames = 0, bad_norm = 0, on_grid = 0;
  std::int64_t last_t = 0, max_gap_us = 0, max_gap_at_us = 0;
  bool have_last = false;
  std::size_t next_event = 0;
  ErrWindow first, last, hour;
  std::vector<double> hourly_rms;
  const std::int64_t first_from = static_cast<std::int64_t>(o.settle_s * 1e6);
  const std::int64_t first_to = static_cast<std::int64_t>(o.clean_s * 1e6);
  const std::int64_t last_from = total_us - first_to + first_from;
  sim::FrameSink sink([&](const sim::OutRow& r, const proto::Frame& f) {
    ++frames;
    if (have_last && r.t_us - last_t > max_gap_us) {
      max_gap_us = r.t_us - last_t;
      max_gap_at_us = last_t;
    }
    last_t = r.t_us;
    have_last = true;
    if ((f.flags & app::nflag::kNotInitialised) != 0u) return;
    if (f.q[0] == 0 && f.q[1] == 0 && f.q[2] == 0 && f.q[3] == 0) {
      ++nan_frames;
      return;
    }
    const double n = std::sqrt(r.q[0] * r.q[0] + r.q[1] * r.q[1] + r.q[2] * r.q[2] + r.q[3] * r.q[3]);
    if (std::fabs(n - 1.0) > 1e-3) ++bad_norm;
    if (r.t_us < 0 || r.t_us % kRowUs != 0) return;  // polled after a time-out: no row time
    ++on_grid;
    const std::size_t i = static_cast<std::size_t>((r.t_us % kLoopUs) / kRowUs);
    const marg_host::Quatd& q = g.rows[i].truth;
    const double dot = std::fabs(q[0] * r.q[0] + q[1] * r.q[1] + q[2] * r.q[2] + q[3] * r.q[3]) / n;
    const double e = 2.0 * std::acos(std::min(1.0, dot)) * 180.0 / kPi;
    hour.add(e);
    while (next_event < events.size() && events[next_event].from_us <= r.t_us) ++next_event;
    if (next_event > 0) {
      Event& ev = events[next_event - 1];
      ev.peak_deg = std::max(ev.peak_deg, e);
      if (ev.back_us < 0 && r.t_us >= ev.to_us && e <= 2.0) ev.back_us = r.t_us;
    }
    if (r.t_us >= first_from && r.t_us < first_to) first.add(e);
    if (r.t_us >= last_from) last.add(e);
  });
  app::Node node(*rig.imu, *rig.mag, *rig.drdy, rig.clock, sink, &rig.storage, config);
  LoopSource source(rig.clock, g, total_rows, *rig.imu_model, *rig.mag_model, mags);
  source.prime();
  if (node.start() != hal::Status::Ok) {
    std::fprintf(stderr, "marg-soak: node start-up failed\n");
    return 1;
  }
  const std::int64_t now0 = rig.clock.now_us();
  t0 = now0 < sim::kReplayOriginUs ? sim::kReplayOriginUs : (now0 / 1000 + 1) * 1000;
  node.set_time_origin(t0);
  source.start(t0);
  rig.imu_model->data_ready_line().clear();
  rig.clock.advance_to(t0);

  // Bus faults go onto their model a second before they start and come off once spent, so
  // the models' fault lists stay short; their hits are summed per kind on the way out.
  std::size_t next_fault = 0, next_stall = 0;
  std::uint64_t bus_hits = 0, other_hits = 0, steps = 0;
  const auto retire = [&](bool all) {
    const std::int64_t now = rig.clock.now_us();
    for (const char* dev : {imu_dev, mag_dev}) {
      std::vector<sim::Fault>& fs = rig.model(dev)->faults().all();
      for (auto it = fs.begin(); it != fs.end();) {
        const bool spent = all || now >= it->to_us || (it->count > 0 && it->hits >= it->count) ||
                           (it->kind == sim::FaultKind::Reset && it->fired);
        if (!spent) {
          ++it;
          continue;
        }
        const bool bus = it->kind == sim::FaultKind::Nack || it->kind == sim::FaultKind::Timeout ||
                         it->kind == sim::FaultKind::BusError;
        (bus ? bus_hits : other_hits) += it->hits;
        it = fs.erase(it);
      }
    }
  };
  std::int64_t next_report = static_cast<std::int64_t>(o.report_s * 1e6);
  long rss_first = -1, rss_now = -1;
  bool filter_finite = true;
  std::printf("%8s %8s %10s %10s %10s %10s %10s\n", "sim_h", "wall_s", "rss_KiB", "peak_KiB",
              "rms_deg", "max_deg", "frames");
  while (!source.done() || rig.drdy->pending()) {
    const std::int64_t rel = rig.clock.now_us() - t0;
    while (next_fault < bus_faults.size() && bus_faults[next_fault].fault.from_us <= rel + 1000000) {
      sim::Fault f = bus_faults[next_fault].fault;
      f.from_us += t0;
      if (f.to_us != sim::kNever) f.to_us += t0;
      rig.model(bus_faults[next_fault].device)->faults().add(f);
      ++next_fault;
    }
    if (steps % 1024 == 0) retire(false);
    if (next_stall < stalls.size() && stalls[next_stall].at_us <= rel) {
      rig.clock.advance_to(t0 + stalls[next_stall].at_us + stalls[next_stall].len_us);
      ++next_stall;
    }
    (void)node.step();  // every outcome is counted by the node
    ++steps;
    if (rig.clock.now_us() - t0 >= next_report || (source.done() && !rig.drdy->pending())) {
      const marg::Quat& q = node.filter().orientation();
      filter_finite = filter_finite && q.allFinite();
      rss_now = rss_kib();
      if (rss_first < 0) rss_first = rss_now;
      std::printf("%8.2f %8.1f %10ld %10ld %10.3f %10.3f %10" PRIu64 "\n",
                  static_cast<double>(rig.clock.now_us() - t0) / 3.6e9, wall_s(), rss_now, peak_rss_kib(),
                  hour.rms(), hour.max, frames);
      std::fflush(stdout);
      hourly_rms.push_back(hour.rms());
      hour = ErrWindow{};
      next_report += static_cast<std::int64_t>(o.report_s * 1e6);
    }
  }
  retire(true);

  // What each kind of fault cost: the largest error it caused (until the next fault) and the
  // time from the end of its window until the error was within 2° again.
  std::printf("%-9s %6s %10s %10s %12s %12s\n", "fault", "count", "peak_max", "peak_med", "back_max_s",
              "not_back");
  for (const Kind k : drawn) {
    std::vector<double> peaks;
    double back_max = 0.0;
    int not_back = 0;
    for (const Event& ev : events) {
      if (ev.kind != k) continue;
      peaks.push_back(ev.peak_deg);
      if (ev.back_us < 0) ++not_back;
      else back_max = std::max(back_max, static_cast<double>(ev.back_us - ev.to_us) * 1e-6);
    }
    if (peaks.empty()) continue;
    std::sort(peaks.begin(), peaks.end());
    std::printf("%-9s %6zu %10.2f %10.2f %12.1f %12d\n", kKindName[k], peaks.size(), peaks.back(),
                peaks[peaks.size() / 2], back_max, not_back);
  }

  // The checks.
  const app::NodeCounters& c = node.counters();
  const proto::DecoderCounters& d = sink.counters();
  int failed = 0;
  const auto check = [&](bool ok, const char* what, const std::string& detail) {
    std::printf("%s %s: %s\n", ok ? "ok  " : "FAIL", what, detail.c_str());
    if (!ok) ++failed;
  };
  const auto s = [](const char* fmt, auto... args) {
    char b[256];
    std::snprintf(b, sizeof b, fmt, args...);
    return std::string(b);
  };
  const std::uint64_t lost_rows = static_cast<std::uint64_t>(source.played()) - on_grid;
  const double allowed_lost = affected_s * 1000.0;
  check(nan_frames == 0 && bad_norm == 0 && filter_finite, "no NaN",
        s("%" PRIu64 " all-zero (non-finite) quaternions, %" PRIu64 " not unit, filter state %s", nan_frames,
          bad_norm, filter_finite ? "finite" : "NOT finite"));
  check(source.played() == total_rows && max_gap_us <= 1000000, "no stall",
        s("%" PRId64 "/%" PRId64 " rows converted; longest gap between frames %.1f ms (at %.1f s)",
          source.played(), total_rows, static_cast<double>(max_gap_us) / 1e3,
          static_cast<double>(max_gap_at_us) / 1e6));
  check(frames == c.lines && frames == d.frames && d.errors() == 0 && d.lost == 0 && d.gaps == 0 &&
            d.out_of_order == 0 && c.sink_errors == 0,
        "frames", s("sent %u, decoded %" PRIu64 ", decoder errors %u, lost %u, out of order %u",
                    c.lines, frames, d.errors(), d.lost, d.out_of_order));
  check(steps == static_cast<std::uint64_t>(c.drdy_edges) + c.drdy_timeouts &&
            steps == static_cast<std::uint64_t>(c.imu_samples) + c.imu_read_errors + c.imu_not_ready &&
            c.lines == c.imu_samples + c.imu_read_errors && c.mag_fresh + c.mag_stale == c.imu_samples,
        "counters", s("steps %" PRIu64 " = edges %u + time-outs %u = good %u + failed %u + not ready %u; "
                      "fresh %u + stale %u",
                      steps, c.drdy_edges, c.drdy_timeouts, c.imu_samples, c.imu_read_errors, c.imu_not_ready,
                      c.mag_fresh, c.mag_stale));
  check(static_cast<std::int64_t>(c.drdy_edges) + c.drdy_dropped <= source.played(), "edges",
        s("served %u + dropped %u <= conversions %" PRId64, c.drdy_edges, c.drdy_dropped, source.played()));
  check(node.bus_errors() == bus_hits, "bus errors",
        s("drivers counted %u, bus faults hit %" PRIu64 " (resets/stuck/wrongid/nodrdy hits %" PRIu64
          "; recoveries %u, failed %u, stuck %u)",
          node.bus_errors(), bus_hits, other_hits, c.recoveries, c.recovery_failures, c.stuck));
  check(static_cast<double>(lost_rows) <= allowed_lost, "samples",
        s("%" PRIu64 " of %" PRId64 " rows without a sample on their time (edges dropped %u, time-outs %u); "
          "allowed %.0f (fault windows)",
          lost_rows, source.played(), c.drdy_dropped, c.drdy_timeouts, allowed_lost));
  const double bound = std::max(1.5 * first.rms(), first.rms() + 0.5);
  check(first.n > 0 && last.n > 0 && last.rms() <= bound && first.rms() < 5.0 && last.rms() < 5.0, "accuracy",
        s("RMS error %.3f deg over [%.0f, %.0f) s, %.3f deg over the last %.0f s (bound %.3f); max %.2f / %.2f deg",
          first.rms(), o.settle_s, o.clean_s, last.rms(), o.clean_s - o.settle_s, bound, first.max, last.max));
  check(rss_now - rss_first <= 1024, "memory",
        s("RSS %ld KiB at the first report, %ld KiB at the end; peak %ld KiB", rss_first, rss_now, peak_rss_kib()));
  std::printf("wall time %.1f s for %.2f simulated hours (%.0fx real time); %s\n", wall_s(), o.sim_s / 3600.0,
              o.sim_s / wall_s(), failed == 0 ? "all checks passed" : "CHECKS FAILED");
  return failed == 0 ? 0 : 1;
}
