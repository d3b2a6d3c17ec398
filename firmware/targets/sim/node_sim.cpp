// node-sim: the whole firmware (drivers, application, AGOF core) on the simulation HAL, over
// register-level chip models fed by a recording. Writes t,qw,qx,qy,qz (t in seconds from the
// recording start, sensor→NWU quaternion) for every sample the node sent once its filter
// was initialised, and a counter summary on stderr. The node's output stream itself (binary
// frames, docs/protocol.md, or text lines) can also go to a serial device / pty / file or a
// TCP receiver, paced to the recording's time if asked.
//
//   node-sim --recording FILE [--chips lsm6dsox+lis3mdl|icm20948] [--fault SPEC]...
//            [--calibration BLOB] [--chip-error KEY=VALUES]... [--no-self-test] [--out OUT.csv]
//            [--format binary|text] [--node-id N] [--raw] [--bias]
//            [--serial PATH [--baud N] | --serial-file FILE | --tcp HOST:PORT] [--speed X]
//            [--write-timeout MS] [--commands FILE] [--replies FILE] [--fifo]
//            [--clock-offset-us US] [--clock-ppm PPM] [--latency-jitter-us US] [--latency-seed N]
//            [--truth FILE] [--start-at S]
// The node's clock (its frames' stamps) can start at an offset and, against the wall clock of
// a paced link, run fast or slow; the link can add a seeded latency. --truth then writes,
// per frame sent, the wall instant its stamp stands for: what a receiver's alignment of the
// node's clock to its own should find.
// Commands (docs/protocol.md section 11) come from the link (the pty/tty or the TCP socket
// is read too) and from a --commands script of "<seconds> <command>" lines; replies to the
// script's commands (and any others) are printed on stderr or written to --replies.
// SPEC syntax: sim/bus/include/sim/fault.hpp (e.g. lis3mdl:nack@reg=0x28,from=2.0s,count=10).
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "hal/linux/backends.hpp"
#include "hal/linux/byte_source.hpp"
#include "link.hpp"
#include "rig.hpp"

namespace {

bool parse_ul(const std::string& s, unsigned long max, unsigned long& v) {
  char* end = nullptr;
  v = std::strtoul(s.c_str(), &end, 0);
  return end != s.c_str() && *end == '\0' && v <= max;
}

bool parse_num(const std::string& s, double lo, double hi, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0' && v >= lo && v <= hi;
}

/// Between the node and its paced link: notes every frame that went out (decoded from the
/// bytes written) with the wall time it left, for --truth.
class TruthSink final : public hal::ByteSink {
 public:
  struct Sent {
    std::uint8_t node;
    std::uint32_t seq;
    std::uint32_t t_wire_us;
    std::int64_t sent_ns;
    double drawn_us;
  };
  explicit TruthSink(sim::LinkSink& link) : link_(link) {}
  hal::Status write(hal::ConstBytes data) override {
    const hal::Status s = link_.write(data);
    if (s == hal::Status::Ok)
      dec_.feed(data, [&](const proto::Frame& f) { sent_.push_back({f.node_id, f.seq, f.t_us, link_.last_sent_ns(), link_.last_drawn_us()}); });
    return s;
  }
  [[nodiscard]] const std::vector<Sent>& sent() const { return sent_; }

 private:
  sim::LinkSink& link_;
  proto::Decoder dec_;
  std::vector<Sent> sent_;
};

int usage() {
  std::fprintf(stderr,
               "usage: node-sim --recording FILE [--chips lsm6dsox+lis3mdl|icm20948]\n"
               "                [--fault SPEC]... [--calibration BLOB] [--chip-error KEY=VALUES]...\n"
               "                [--storage FILE] [--no-self-test] [--out OUT.csv]\n"
               "  --storage    the node's persistent store (calibration A/B slots) in FILE: loaded at\n"
               "               start (absent: blank), rewritten whole (tmp + rename) after every write\n"
               "                [--format binary|text] [--node-id N] [--raw] [--bias]\n"
               "                [--serial PATH [--baud N] | --serial-file FILE | --tcp HOST:PORT]\n"
               "                [--speed X] [--write-timeout MS] [--commands FILE] [--replies FILE]\n"
               "  --out        t,qw,qx,qy,qz of every sample sent once the filter is initialised\n"
               "  --format     the node's output: binary frames (default) or text lines\n"
               "  --node-id    node id in the frames (default 1); --raw / --bias add those blocks\n"
               "  --serial     also write the stream to a tty, pty or pipe (raw 8N1 at --baud, default 115200);\n"
               "               a path that is not a device is refused (never created)\n"
               "  --serial-file  the same stream appended to a regular file (created when absent)\n"
               "  --tcp        also write the stream to a TCP receiver (connects as a client)\n"
               "  --speed      pace the output: 1 = the recording's time, 0 = as fast as possible (default)\n"
               "  --write-timeout  ms a write may block before the frame counts as lost (default 5000)\n"
               "  --commands   a script of '<seconds> <command>' lines (seconds into the recording) sent to\n"
               "               the node's command channel, as frames (binary) or lines (--format text)\n"
               "  --replies    write '<seconds> <reply line>' per reply there (default: stderr)\n"
               "  --fifo       read the accelerometer/gyro through its FIFO (every sample batched while\n"
               "               the node was late is fed in order); default: one sample per data-ready edge\n"
               "  --clock-offset-us US  the node's us counter at the recording start (default 0; the\n"
               "               32-bit stamp on the wire wraps every 2^32 us)\n"
               "  --clock-ppm PPM  the node's clock runs PPM fast (negative: slow) against the wall\n"
               "               clock of the link, |PPM| <= 1000 (needs --speed > 0)\n"
               "  --latency-jitter-us US  each frame held back by an exponential latency of mean US,\n"
               "               in order (a frame never overtakes the one before); needs --speed > 0\n"
               "  --latency-seed N  seed of that latency (default 1)\n"
               "  --start-at S  the recording's t = 0 happens at S, seconds of the steady clock (Linux\n"
               "               CLOCK_MONOTONIC), so several node-sims replay in step (needs a link, --speed > 0)\n"
               "  --truth FILE  per frame sent on the link: node,seq,node_us,true_s,sent_s — the raw\n"
               "               stamp, the wall instant it stands for and when it left (steady clock, s)\n"
               "  (--out or a link is required)\n"
               "  SPEC := DEVICE:KIND[@key=value,...]\n"
               "    DEVICE lsm6dsox|lis3mdl (chip set lsm6dsox+lis3mdl), icm20948|ak09916 (icm20948)\n"
               "    KIND   nack|timeout|buserror|stuck|wrongid|reset|nodrdy|overrun; device node: stall\n"
               "    keys   reg=0xNN  from=TIME  to=TIME | for=TIME  count=N  value=0xNN\n"
               "    TIME   seconds into the recording, suffix s|ms|us; no from/to: from power-up\n"
               "  e.g. --fault lis3mdl:nack@reg=0x28,from=2.0s,count=10 --fault lsm6dsox:reset@from=5s\n"
               "       --fault node:stall@from=3s,for=150ms (the node not run for 150 ms)\n"
               "%s", sim::kChipErrorHelp);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string recording, out_path, chips = "lsm6dsox+lis3mdl", cal_path, serial_path, tcp_addr, storage_path;
  std::string commands_path, replies_path, truth_path;
  double clock_ppm = 0.0, jitter_us = 0.0, start_at = -1.0;
  unsigned long long clock_offset_us = 0, latency_seed = 1;
  unsigned long baud = 115200, write_timeout_ms = 5000;
  double speed = 0.0;
  bool serial_file = false;  // --serial-file: a regular file may be created
  std::vector<sim::FaultSpec> faults;
  sim::ChipErrors chip_errors;
  bool have_chip_errors = false;
  app::NodeConfig config;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& dst) {
      if (i + 1 >= argc) return false;
      dst = argv[++i];
      return true;
    };
    std::string v;
    unsigned long n = 0;
    if (a == "--recording") { if (!value(recording)) return usage(); }
    else if (a == "--out") { if (!value(out_path)) return usage(); }
    else if (a == "--chips") { if (!value(chips)) return usage(); }
    else if (a == "--calibration") { if (!value(cal_path)) return usage(); }
    else if (a == "--storage") { if (!value(storage_path)) return usage(); }
    else if (a == "--no-self-test") { config.self_test = false; }
    else if (a == "--fifo") { config.fifo = true; }
    else if (a == "--format") {
      if (!value(v)) return usage();
      if (v == "binary") config.output.format = app::OutputFormat::Binary;
      else if (v == "text") config.output.format = app::OutputFormat::Text;
      else return usage();
    } else if (a == "--node-id") {
      if (!value(v) || !parse_ul(v, 255, n)) return usage();
      config.output.node_id = static_cast<std::uint8_t>(n);
    } else if (a == "--raw") { config.output.raw_block = true; }
    else if (a == "--bias") { config.output.bias_block = true; }
    else if (a == "--serial") { if (!value(serial_path)) return usage(); }
    else if (a == "--serial-file") { if (!value(serial_path)) return usage(); serial_file = true; }
    else if (a == "--baud") { if (!value(v) || !parse_ul(v, 4000000, baud)) return usage(); }
    else if (a == "--tcp") { if (!value(tcp_addr)) return usage(); }
    else if (a == "--commands") { if (!value(commands_path)) return usage(); }
    else if (a == "--replies") { if (!value(replies_path)) return usage(); }
    else if (a == "--write-timeout") { if (!value(v) || !parse_ul(v, 600000, write_timeout_ms)) return usage(); }
    else if (a == "--speed") {
      if (!value(v)) return usage();
      char* end = nullptr;
      speed = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(speed >= 0.0)) return usage();
    }
    else if (a == "--clock-ppm") { if (!value(v) || !parse_num(v, -1000.0, 1000.0, clock_ppm)) return usage(); }
    else if (a == "--latency-jitter-us") { if (!value(v) || !parse_num(v, 0.0, 1e6, jitter_us)) return usage(); }
    else if (a == "--clock-offset-us" || a == "--latency-seed") {
      if (!value(v)) return usage();
      char* end = nullptr;
      const unsigned long long x = std::strtoull(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0' || v[0] == '-' || x > (1ull << 62)) return usage();
      (a == "--latency-seed" ? latency_seed : clock_offset_us) = x;
    }
    else if (a == "--truth") { if (!value(truth_path)) return usage(); }
    else if (a == "--start-at") { if (!value(v) || !parse_num(v, 0.0, 1e12, start_at)) return usage(); }
    else if (a == "--chip-error") {
      if (!value(v)) return usage();
      std::string err;
      if (!sim::parse_chip_error(v, chip_errors, err)) {
        std::fprintf(stderr, "node-sim: --chip-error %s: %s\n", v.c_str(), err.c_str());
        return 2;
      }
      have_chip_errors = true;
    }
    else if (a == "--fault") {
      if (!value(v)) return usage();
      sim::FaultSpec f;
      std::string err;
      if (!sim::parse_fault_spec(v, f, err)) {
        std::fprintf(stderr, "node-sim: --fault %s: %s\n", v.c_str(), err.c_str());
        return 2;
      }
      faults.push_back(f);
    } else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else {
      std::fprintf(stderr, "node-sim: unknown argument '%s'\n", a.c_str());
      return usage();
    }
  }
  if (recording.empty() || (out_path.empty() && serial_path.empty() && tcp_addr.empty())) return usage();
  if (!serial_path.empty() && !tcp_addr.empty()) {
    std::fprintf(stderr, "node-sim: --serial and --tcp: choose one\n");
    return 2;
  }
  if ((clock_ppm != 0.0 || jitter_us > 0.0) && !(speed > 0.0)) {
    std::fprintf(stderr, "node-sim: --clock-ppm and --latency-jitter-us act against the wall clock: they need --speed > 0\n");
    return 2;
  }
  if (start_at >= 0.0 && (!(speed > 0.0) || (serial_path.empty() && tcp_addr.empty()))) {
    std::fprintf(stderr, "node-sim: --start-at paces a link: it needs --serial, --serial-file or --tcp and --speed > 0\n");
    return 2;
  }
  if (start_at >= 0.0) {
    const double now_s = static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::steady_clock::now().time_since_epoch()).count()) * 1e-9;
    if (start_at <= now_s) {
      std::fprintf(stderr, "node-sim: --start-at %.6f has passed (the steady clock reads %.6f)\n", start_at, now_s);
      return 2;
    }
  }
  if (!truth_path.empty() && (!(speed > 0.0) || (serial_path.empty() && tcp_addr.empty()) ||
                              config.output.format != app::OutputFormat::Binary)) {
    std::fprintf(stderr, "node-sim: --truth needs a link (--serial, --serial-file or --tcp), --speed > 0 and binary frames\n");
    return 2;
  }
  if (!sim::valid_chip_set(chips)) {
    std::fprintf(stderr, "node-sim: unknown chip set '%s'\n", chips.c_str());
    return 2;
  }

  std::vector<sim::ScriptCommand> script_cmds;
  if (!commands_path.empty()) {
    std::string serr;
    if (!sim::load_command_script(commands_path, script_cmds, serr)) {
      std::fprintf(stderr, "node-sim: --commands %s\n", serr.c_str());
      return 2;
    }
  }
  std::FILE* replies = stderr;
  if (!replies_path.empty()) {
    replies = std::fopen(replies_path.c_str(), "w");
    if (replies == nullptr) {
      std::fprintf(stderr, "node-sim: cannot write '%s'\n", replies_path.c_str());
      return 1;
    }
  }

  marg_host::Recording rec;
  marg_host::ReadError rerr;
  if (!marg_host::load_recording(recording, rec, rerr)) {
    std::fprintf(stderr, "node-sim: %s\n", rerr.str().c_str());
    return 1;
  }
  sim::Rig rig(chips);
  rig.time_offset_us = static_cast<std::int64_t>(clock_offset_us);
  if (have_chip_errors) rig.set_chip_errors(chip_errors);
  if (!storage_path.empty() && !rig.storage.attach_file(storage_path)) {
    std::fprintf(stderr, "node-sim: cannot read storage '%s'\n", storage_path.c_str());
    return 1;
  }
  if (!cal_path.empty() && !rig.storage.load_file(cal_path)) {
    std::fprintf(stderr, "node-sim: cannot read calibration '%s'\n", cal_path.c_str());
    return 1;
  }
  // The link (optional): where the node's own byte stream goes besides the decoded --out.
  hal::lnx::RealSys sys;
  std::unique_ptr<hal::lnx::SerialSink> serial;
  std::unique_ptr<sim::TcpSink> tcp;
  hal::lnx::SerialSource link_in(sys);
  bool have_link_in = false;
  hal::ByteSink* transport = nullptr;
  std::string link_name;
  if (!serial_path.empty()) {
    serial = std::make_unique<hal::lnx::SerialSink>(sys);
    const hal::Status s = serial->open(serial_path.c_str(), static_cast<unsigned>(baud),
                                       static_cast<int>(write_timeout_ms),
                                       serial_file ? hal::lnx::SerialSink::Target::File
                                                   : hal::lnx::SerialSink::Target::Device);
    if (s != hal::Status::Ok) {
      std::fprintf(stderr, "node-sim: %s: %s%s\n", serial_path.c_str(), hal::to_string(s),
                   serial->not_a_device() ? " (not a device; --serial-file writes a file)" : "");
      return 1;
    }
    transport = serial.get();
    link_name = serial_path;
    // The downlink: a tty or pty is read back (a plain file or FIFO has no downlink).
    if (serial->is_tty()) have_link_in = link_in.open(serial_path.c_str()) == hal::Status::Ok;
  } else if (!tcp_addr.empty()) {
    std::string host, port, cerr;
    if (!sim::split_host_port(tcp_addr, host, port)) return usage();
    tcp = std::make_unique<sim::TcpSink>();
    if (!tcp->connect(host, port, 5000, static_cast<int>(write_timeout_ms), cerr)) {
      std::fprintf(stderr, "node-sim: --tcp %s\n", cerr.c_str());
      return 1;
    }
    transport = tcp.get();
    link_name = "tcp " + tcp_addr;
    link_in.attach(tcp->fd());
    have_link_in = true;
  }
  std::unique_ptr<sim::LinkSink> link;
  if (transport != nullptr) {
    link = std::make_unique<sim::LinkSink>(*transport, rig.clock, speed);
    link->set_clock_ppm(clock_ppm);
    link->set_latency_jitter(jitter_us, latency_seed);
  }
  // How late the recording started against --start-at (> 0: the frames due by then left in a
  // burst, so the replay was not in step: exit status 1).
  std::int64_t start_late_ns = 0;
  if (link && start_at >= 0.0) {
    sim::LinkSink* l = link.get();
    const auto wall_ns = static_cast<std::int64_t>(std::llround(start_at * 1e9));
    rig.on_recording_start = [l, wall_ns, &start_late_ns](std::int64_t t0) {
      const std::int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                      std::chrono::steady_clock::now().time_since_epoch()).count();
      start_late_ns = now_ns - wall_ns;
      l->anchor(t0, wall_ns);
    };
  }
  std::unique_ptr<TruthSink> truth;
  if (link && !truth_path.empty()) truth = std::make_unique<TruthSink>(*link);
  hal::ByteSink* node_link = truth ? static_cast<hal::ByteSink*>(truth.get()) : link.get();

  sim::ScriptSource script(rig.clock, script_cmds, config.output.format == app::OutputFormat::Text);
  sim::ChainSource downlink(script_cmds.empty() ? nullptr : &script, have_link_in ? &link_in : nullptr);
  const bool any_downlink = !script_cmds.empty() || have_link_in;

  std::unique_ptr<sim::PacedSource> paced;
  if (link) paced = std::make_unique<sim::PacedSource>(downlink, *link);
  hal::ByteSource* dl = paced ? static_cast<hal::ByteSource*>(paced.get()) : &downlink;

  sim::RunResult res;
  std::string err;
  const bool ok = sim::run_recording(rig, rec, faults, config, res, err, node_link,
                                     any_downlink ? dl : nullptr,
                                     script_cmds.empty() ? nullptr : &script);
  if (!ok) std::fprintf(stderr, "node-sim: %s\n", err.c_str());
  // Close the link first: a receiver waiting for the end of the stream sees it now.
  serial.reset();
  tcp.reset();

  bool write_ok = true;
  for (const sim::ReplyRow& r : res.replies) {
    char line[proto::kMaxReplyText + 32];
    (void)proto::format_reply_line(r.reply, line, sizeof line);
    std::fprintf(replies, "%.6f %s", static_cast<double>(r.t_us) * 1e-6, line);
  }
  if (replies != stderr) write_ok = std::fclose(replies) == 0;

  if (truth) {
    // The stamp of each frame, unwrapped, is origin + (data-ready time on the node's clock):
    // the wall instant of that virtual time is the truth.
    std::FILE* f = std::fopen(truth_path.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "node-sim: cannot write '%s'\n", truth_path.c_str());
      return 1;
    }
    std::fprintf(f, "node,seq,node_us,true_s,sent_s,drawn_s\n");
    const std::int64_t origin = res.t0_us - rig.time_offset_us;
    // The first stamp's wrap count: the one nearest the offset (the counter at the start).
    std::int64_t ext = 0;
    std::uint32_t prev = 0;
    bool first = true;
    for (const TruthSink::Sent& x : truth->sent()) {
      if (first) {
        const std::int64_t wrap = std::int64_t(1) << 32;
        ext = (rig.time_offset_us / wrap) * wrap + x.t_wire_us;
        if (ext < rig.time_offset_us - wrap / 2) ext += wrap;
        first = false;
      } else {
        ext += static_cast<std::int32_t>(x.t_wire_us - prev);
      }
      prev = x.t_wire_us;
      std::fprintf(f, "%u,%" PRIu32 ",%" PRIu32 ",%.9f,%.9f,%.9f\n", static_cast<unsigned>(x.node), x.seq, x.t_wire_us,
                   static_cast<double>(link->wall_ns_at(origin + ext)) * 1e-9, static_cast<double>(x.sent_ns) * 1e-9,
                   x.drawn_us * 1e-6);
    }
    write_ok = std::fclose(f) == 0 && write_ok;
  }

  std::size_t written = 0;
  if (!out_path.empty()) {
    std::FILE* f = std::fopen(out_path.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "node-sim: cannot write '%s'\n", out_path.c_str());
      return 1;
    }
    std::fprintf(f, "t,qw,qx,qy,qz\n");
    // t from the recording start whatever --clock-offset-us: the rows are unwrapped from the
    // first wire stamp (the offset modulo 2^32 plus the first row's time).
    const std::int64_t out_shift = static_cast<std::int64_t>(clock_offset_us % (1ull << 32));
    for (const sim::OutRow& r : res.rows) {
      if (r.flags & app::nflag::kNotInitialised) continue;
      std::fprintf(f, "%.6f,%.6f,%.6f,%.6f,%.6f\n", static_cast<double>(r.t_us - out_shift) * 1e-6, r.q[0], r.q[1],
                   r.q[2], r.q[3]);
      ++written;
    }
    write_ok = std::fclose(f) == 0 && write_ok;
  }

  const app::NodeCounters& c = res.counters;
  const app::StartupReport& s = res.startup;
  std::fprintf(stderr,
               "node-sim: %s, chips %s, %zu rows replayed, %zu rows written to %s\n"
               "  start-up: imu %s, imu self-test %s, mag %s, mag self-test %s, calibration %s\n"
               "  lines %u (seq 0..%u), drdy edges %u, drdy timeouts %u, drdy dropped %u\n"
               "  imu samples %u, not ready %u, read errors %u; mag fresh %u, stale %u, read errors %u\n"
               "  bus errors %u, stuck %u, config checks %u, mismatches %u, recoveries %u, "
               "recovery failures %u\n"
               "  filter not advanced %u, sink errors %u, injected fault hits %u, parse errors %u\n",
               rec.name.c_str(), chips.c_str(), res.rows_played, written, out_path.empty() ? "(no --out)" : out_path.c_str(),
               hal::to_string(s.imu_init), hal::to_string(s.imu_self_test), hal::to_string(s.mag_init),
               hal::to_string(s.mag_self_test), hal::to_string(s.calibration), c.lines,
               c.lines > 0 ? c.lines - 1 : 0, c.drdy_edges, c.drdy_timeouts, c.drdy_dropped,
               c.imu_samples, c.imu_not_ready, c.imu_read_errors, c.mag_fresh, c.mag_stale,
               c.mag_read_errors, res.bus_errors, c.stuck, c.config_checks, c.config_mismatches,
               c.recoveries, c.recovery_failures, c.filter_not_advanced, c.sink_errors, res.fault_hits,
               res.parse_errors);
  if (config.fifo || res.stalls > 0) {
    std::fprintf(stderr,
                 "  fifo %s: reads %u, backlog samples recovered %u, lost %u in %u gaps, duplicates %u, "
                 "stuck dropped %u; stalls %u\n",
                 config.fifo ? hal::to_string(s.fifo) : "off", c.fifo_reads, c.fifo_backlog, c.fifo_lost, c.fifo_gaps,
                 c.fifo_duplicates, c.fifo_stuck_dropped, res.stalls);
  }
  if (any_downlink) {
    const app::CommandCounters& k = res.commands;
    std::fprintf(stderr,
                 "  commands: bytes %u, frames %u, lines %u, acks %u, nacks %u (", k.bytes, k.frames, k.lines,
                 k.acks, k.nacks);
    for (std::size_t i = 1; i < proto::kReasonCount; ++i)
      std::fprintf(stderr, "%s%s %u", i > 1 ? ", " : "", proto::reason_name(static_cast<proto::Reason>(i)),
                   k.by_reason[i]);
    std::fprintf(stderr, "), replies %zu, reboots %u\n", res.replies.size(), res.reboots);
  }
  if (link) {
    std::fprintf(stderr, "  link %s: %s, %llu bytes, %u failed writes%s\n", link_name.c_str(),
                 config.output.format == app::OutputFormat::Text ? "text" : "binary",
                 static_cast<unsigned long long>(link->bytes()), link->failures(),
                 link->dead() ? " (gave up: link dead)" : "");
  }
  if (start_late_ns > 0)
    std::fprintf(stderr, "node-sim: the recording started %.3f ms after --start-at: the frames due by then left at once\n",
                 static_cast<double>(start_late_ns) * 1e-6);
  return ok && write_ok && !(link && link->dead()) && start_late_ns <= 0 ? 0 : 1;
}
