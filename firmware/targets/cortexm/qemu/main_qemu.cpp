// The firmware under QEMU (mps2-an386 Cortex-M4F, mps2-an385 Cortex-M3, microbit Cortex-M0):
// the same node application (app::Node), drivers and filter core as on the board, over the
// simulation's register-level chip models compiled for the target (sim/bus's headers with
// MARG_SIM_STATIC, the clock and bus of ../simstatic/src), fed from a binary recording read through
// semihosting; the node's output stream goes to the emulated UART, the exit status through
// semihosting (SYS_EXIT_EXTENDED), so ctest can run it.
//
// Command line (QEMU: -semihosting-config enable=on,target=native,arg=marg,arg=MODE,...):
//   node  REC.bin [--fault SPEC]... [--no-self-test]   node-sim's run: frames on the UART TX,
//         [--storage FILE] [--await-downlink [--release-at T]]  commands read from its RX (docs/protocol.md 11)
//   fixed REC.bin                                       fixed core over the rows (harness.hpp lines)
//   float REC.bin                                       float core over the rows (harness.hpp lines)
//   bench REC.bin [N]                                   instructions per update of each core
//   calbench REC.bin                                    instructions per sample of each calibration
//                                                       accumulator, of each fit, their RAM and stack
// SPEC: node-sim's fault syntax (sim/bus/include/sim/fault.hpp); times as 2s, 2.5s, 300ms, 10us.
// --storage FILE: the calibration record's storage is a host file (semihosting), kept across
//   QEMU runs, instead of RAM (the emulated machines have no persistent flash).
// --release-at T (with --await-downlink): the input has two batches, each ended by an EOT; the
//   first reaches the node at the start, the second once the node's clock is T past the
//   start (e.g. `cal mag start`, then `cal mag stop` after the tumble: the benchmark's fit).
// --await-downlink: before the replay starts, wait (at most kAwaitDownlinkMs of guest time; with
//   -icount shift=0 that is 2.5·10⁸ instructions of the wait loop) for
//   an EOT byte (0x04) on the UART RX; what came before it reaches the node in order, the EOT
//   itself does not. QEMU-only: QEMU hands serial input to the guest at a pace of its own (its
//   main loop, in wall time) while the guest replays in instruction time, so without the wait
//   the commands would meet the stream at a random sample, or after its end.
// Exit status: 0 ok, 2 usage, 3 recording unreadable, 4 node start-up failed, 70+ a fault.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <new>

#include "app/node.hpp"
#include "bin_replay.hpp"
#include "calib/acc.hpp"
#include "calib/gyro.hpp"
#include "calib/mag.hpp"
#include "cortexm/harness.hpp"
#include "drivers/lis3mdl.hpp"
#include "drivers/lsm6dsox.hpp"
#include "hal/cortexm/cycles.hpp"
#include "hal/cortexm/qemu_board.hpp"
#include "hal/cortexm/semihost.hpp"
#include "hal/cortexm/startup.hpp"
#include "marg/agof.hpp"
#include "marg/gda.hpp"
#include "sim/irq.hpp"
#include "sim/lis3mdl_model.hpp"
#include "sim/lsm6dsox_model.hpp"
#if MARG_CM_FIXED
#include "marg/agof_fixed.hpp"
#include "marg/fixed_boundary.hpp"
#endif

namespace sim {
extern std::uint64_t g_sim_ticks;  // simstatic/src/sim_static.cpp
}

namespace {

namespace sh = hal::cm::semihost;
using cortexm::LineWriter;

constexpr std::int64_t kReplayOriginUs = 2000000;  // sim::kReplayOriginUs (rig.hpp)

void say(LineWriter& w) { sh::write0(w.c_str()); }

// --- command line ---------------------------------------------------------------------
constexpr int kMaxArgs = 16;
char g_cmdline[512];
char* g_argv[kMaxArgs];
int g_argc = 0;

void split_cmdline() {
  if (!sh::cmdline(g_cmdline, sizeof g_cmdline)) return;
  char* p = g_cmdline;
  while (*p != '\0' && g_argc < kMaxArgs) {
    while (*p == ' ') *p++ = '\0';
    if (*p == '\0') break;
    g_argv[g_argc++] = p;
    while (*p != '\0' && *p != ' ') ++p;
  }
}

bool eq(const char* a, const char* b) { return std::strcmp(a, b) == 0; }

// --- fault spec (node-sim's syntax, integers and decimals by hand: no strtod) -------------
bool parse_uint(const char* s, const char* end, std::uint32_t max, std::uint32_t& out) {
  std::uint64_t v = 0;
  int base = 10;
  if (end - s > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    base = 16;
    s += 2;
  }
  if (s >= end) return false;
  for (; s < end; ++s) {
    int d;
    if (*s >= '0' && *s <= '9') d = *s - '0';
    else if (base == 16 && *s >= 'a' && *s <= 'f') d = *s - 'a' + 10;
    else if (base == 16 && *s >= 'A' && *s <= 'F') d = *s - 'A' + 10;
    else return false;
    v = v * static_cast<unsigned>(base) + static_cast<unsigned>(d);
    if (v > max) return false;
  }
  out = static_cast<std::uint32_t>(v);
  return true;
}

bool parse_time(const char* s, const char* end, std::int64_t& us) {
  std::int64_t whole = 0, frac = 0, frac_div = 1;
  const char* p = s;
  for (; p < end && *p >= '0' && *p <= '9'; ++p) whole = whole * 10 + (*p - '0');
  if (p < end && *p == '.') {
    for (++p; p < end && *p >= '0' && *p <= '9'; ++p) {
      if (frac_div < 1000000) {
        frac = frac * 10 + (*p - '0');
        frac_div *= 10;
      }
    }
  }
  if (p == s) return false;
  const std::size_t ulen = static_cast<std::size_t>(end - p);
  std::int64_t scale;
  if (ulen == 0 || (ulen == 1 && p[0] == 's')) scale = 1000000;
  else if (ulen == 2 && p[0] == 'm' && p[1] == 's') scale = 1000;
  else if (ulen == 2 && p[0] == 'u' && p[1] == 's') scale = 1;
  else return false;
  us = whole * scale + (frac * scale + frac_div / 2) / frac_div;
  return true;
}

struct FaultArg {
  int device = -1;  // 0 lsm6dsox, 1 lis3mdl
  sim::Fault fault;
  bool relative = false;
};

bool parse_fault(const char* text, FaultArg& out) {
  out = FaultArg{};
  const char* colon = std::strchr(text, ':');
  if (colon == nullptr) return false;
  const std::size_t dlen = static_cast<std::size_t>(colon - text);
  if (dlen == 8 && std::strncmp(text, "lsm6dsox", 8) == 0) out.device = 0;
  else if (dlen == 7 && std::strncmp(text, "lis3mdl", 7) == 0) out.device = 1;
  else return false;
  const char* kind = colon + 1;
  const char* at = std::strchr(kind, '@');
  const char* kend = at != nullptr ? at : kind + std::strlen(kind);
  static const struct { const char* name; sim::FaultKind k; } kinds[] = {
      {"nack", sim::FaultKind::Nack},   {"timeout", sim::FaultKind::Timeout},
      {"buserror", sim::FaultKind::BusError}, {"stuck", sim::FaultKind::Stuck},
      {"wrongid", sim::FaultKind::WrongId},   {"reset", sim::FaultKind::Reset},
      {"nodrdy", sim::FaultKind::NoDrdy}};
  bool found = false;
  for (const auto& k : kinds) {
    if (std::strlen(k.name) == static_cast<std::size_t>(kend - kind) &&
        std::strncmp(kind, k.name, static_cast<std::size_t>(kend - kind)) == 0) {
      out.fault.kind = k.k;
      found = true;
    }
  }
  if (!found) return false;
  std::int64_t duration = -1;
  bool have_to = false;
  if (at != nullptr) {
    const char* p = at + 1;
    for (;;) {
      const char* comma = std::strchr(p, ',');
      const char* iend = comma != nullptr ? comma : p + std::strlen(p);
      const char* eqp = p;
      while (eqp < iend && *eqp != '=') ++eqp;
      if (eqp == iend) return false;
      const std::size_t klen = static_cast<std::size_t>(eqp - p);
      const char* v = eqp + 1;
      std::uint32_t u = 0;
      std::int64_t t = 0;
      if (klen == 3 && std::strncmp(p, "reg", 3) == 0) {
        if (!parse_uint(v, iend, 0xFF, u)) return false;
        out.fault.reg = static_cast<int>(u);
      } else if (klen == 5 && std::strncmp(p, "value", 5) == 0) {
        if (!parse_uint(v, iend, 0xFF, u)) return false;
        out.fault.value = static_cast<std::uint8_t>(u);
      } else if (klen == 5 && std::strncmp(p, "count", 5) == 0) {
        if (!parse_uint(v, iend, 0xFFFFFFFFu, u) || u == 0) return false;
        out.fault.count = u;
      } else if ((klen == 4 && std::strncmp(p, "from", 4) == 0) || (klen == 2 && std::strncmp(p, "to", 2) == 0) ||
                 (klen == 3 && std::strncmp(p, "for", 3) == 0)) {
        if (!parse_time(v, iend, t)) return false;
        if (klen == 4) out.fault.from_us = t;
        else if (klen == 2) { out.fault.to_us = t; have_to = true; }
        else duration = t;
        out.relative = true;
      } else {
        return false;
      }
      if (comma == nullptr) break;
      p = comma + 1;
    }
  }
  if (duration >= 0) {
    if (have_to) return false;
    out.fault.to_us = out.fault.from_us + duration;
  }
  return out.fault.to_us > out.fault.from_us;
}

// --- node mode ----------------------------------------------------------------------------
/// The calibrators the calibration bench runs side by side (the node holds one at a time).
struct CalBenchSet {
  calib::GyroCalibrator gyro;
  calib::AccCalibrator acc;
  calib::MagCalibrator mag;
  calib::MagFitWork mag_work;  // the fits in slices (the one-shot fits keep theirs on the stack)
  calib::AccFitWork acc_work;
};
/// The in-run baseline as x-io publishes it: GdaSettings::xio() without this project's
/// plausibility screen (all bounds 0), so its cost is the published filter's alone. The screen
/// changes no output on plausible rows (the replayed recordings), only the instruction count.
inline marg::GdaSettings baseline_gda() {
  marg::GdaSettings s = marg::GdaSettings::xio();
  s.max_gyro_rad_s = s.max_acc_m_s2 = s.max_mag_uT = 0.0f;
  return s;
}
/// The cores the direct replay and the benchmark run (one mode per invocation).
struct CoreSet {
  marg::Agof agof{marg::AgofSettings::product_default()};
#if MARG_CM_FIXED
  marg::AgofFixed fixed{marg::to_fixed(marg::AgofSettings::product_default_fixed())};
#endif
  marg::Gda gda{baseline_gda()};
};
/// One static area for what a mode builds in place: the node (node mode), the calibration
/// bench's calibrators (calbench mode) or the cores (float, fixed, bench). Only one mode runs
/// per invocation, and the microbit's 16 KiB RAM has no room for them side by side (the node
/// with the magnetometer fit's workspace needs what the cores' statics took).
constexpr std::size_t kArenaBytes = std::max({sizeof(app::Node), sizeof(CalBenchSet), sizeof(CoreSet)});
alignas(app::Node) alignas(CalBenchSet) alignas(CoreSet) unsigned char g_arena[kArenaBytes];
/// The cores in the arena (float, fixed and bench modes: built once, on first use).
CoreSet& cores() {
  static CoreSet* set = nullptr;
  if (set == nullptr) set = new (g_arena) CoreSet();
  return *set;
}

/// hal::Storage in RAM, blank (0xFF) like erased flash: sim::MemStorage's target twin.
class RamStorage final : public hal::Storage {
 public:
  RamStorage() { std::memset(data_, 0xFF, sizeof data_); }
  [[nodiscard]] std::size_t capacity() const override { return sizeof data_; }
  hal::Status read(std::size_t offset, hal::Bytes out) override {
    if (offset + out.size() > sizeof data_) return hal::Status::InvalidArg;
    std::memcpy(out.data(), data_ + offset, out.size());
    return hal::Status::Ok;
  }
  hal::Status write(std::size_t offset, hal::ConstBytes in) override {
    if (offset + in.size() > sizeof data_) return hal::Status::InvalidArg;
    std::memcpy(data_ + offset, in.data(), in.size());
    return hal::Status::Ok;
  }

 private:
  std::uint8_t data_[512];
};

/// hal::Storage in a host file through semihosting, so that a second QEMU run (a real restart)
/// reads what the first wrote. A new file starts blank (0xFF, like erased flash). Each write
/// goes to the file at once (QEMU's write(2) on the host).
class SemihostStorage final : public hal::Storage {
 public:
  static constexpr std::size_t kCapacity = 512;  // RamStorage's
  /// False when the file can neither be opened nor created, or is shorter than kCapacity.
  [[nodiscard]] bool open(const char* path) {
    fh_ = sh::open_update(path);
    if (fh_ >= 0) {
      std::uint8_t probe[1];
      if (sh::seek(fh_, kCapacity - 1) && sh::read(fh_, probe, 1) == 1) return true;
      sh::close(fh_);
      fh_ = -1;
      return false;
    }
    fh_ = sh::open_create(path);
    if (fh_ < 0) return false;
    std::uint8_t blank[64];
    std::memset(blank, 0xFF, sizeof blank);
    for (std::size_t k = 0; k < kCapacity; k += sizeof blank)
      if (!sh::write(fh_, blank, sizeof blank)) return false;
    return true;
  }
  [[nodiscard]] std::size_t capacity() const override { return kCapacity; }
  hal::Status read(std::size_t offset, hal::Bytes out) override {
    if (fh_ < 0) return hal::Status::IoError;
    if (offset + out.size() > kCapacity) return hal::Status::InvalidArg;
    if (!sh::seek(fh_, offset)) return hal::Status::IoError;
    return sh::read(fh_, out.data(), out.size()) == static_cast<std::int32_t>(out.size()) ? hal::Status::Ok
                                                                                          : hal::Status::IoError;
  }
  hal::Status write(std::size_t offset, hal::ConstBytes in) override {
    if (fh_ < 0) return hal::Status::IoError;
    if (offset + in.size() > kCapacity) return hal::Status::InvalidArg;
    if (!sh::seek(fh_, offset)) return hal::Status::IoError;
    return sh::write(fh_, in.data(), in.size()) ? hal::Status::Ok : hal::Status::IoError;
  }

 private:
  std::int32_t fh_ = -1;
};

/// The node's downlink for --await-downlink: the UART RX ring, read up to its first EOT byte;
/// with a release time (--release-at) the bytes after that EOT stay in the ring until the
/// node's clock has reached it, then pass (EOT bytes are taken out on the way). Holds no bytes
/// of its own (see the file's header comment).
class AwaitedDownlink final : public hal::ByteSource {
 public:
  /// Waits until `eots` EOT bytes have arrived (the bytes stay in the ring) or timeout_ticks
  /// pass. True when they came. A busy loop: with WFI in it QEMU 7.2 (-icount, -serial stdio
  /// from a file) delivered no byte at all in 60 s.
  bool await(std::uint64_t timeout_ticks, std::uint32_t eots) {
    const std::uint64_t t0 = hal::cm::cycles::ticks();
    bool came = true;
    while (hal::cm::board::uart_rx_count(kEot) < eots) {
      if (hal::cm::cycles::ticks() - t0 > timeout_ticks) {
        came = false;
        break;
      }
    }
    waited_ticks_ = hal::cm::cycles::ticks() - t0;
    return came;
  }
  /// The second batch passes once clock reads at least release_us.
  void release_at(hal::Clock* clock, std::int64_t release_us) {
    clock_ = clock;
    release_us_ = release_us;
  }
  hal::Status read(hal::Bytes out, std::size_t& n) override {
    n = 0;
    hal::ByteSource& rx = hal::cm::board::uart_rx();
    if (!first_done_) {  // one byte at a time, so nothing past the first EOT is taken
      while (n < out.size()) {
        std::uint8_t b = 0;
        std::size_t got = 0;
        const hal::Status s = rx.read(hal::Bytes(&b, 1), got);
        if (s != hal::Status::Ok || got == 0) return s;
        if (b == kEot) {
          first_done_ = true;
          break;
        }
        out[n++] = b;
      }
      if (n > 0 || clock_ != nullptr) return hal::Status::Ok;
    }
    if (clock_ != nullptr && clock_->now_us() < release_us_) return hal::Status::Ok;
    const hal::Status s = rx.read(out, n);
    std::size_t k = 0;
    for (std::size_t j = 0; j < n; ++j)
      if (out[j] != kEot) out[k++] = out[j];
    n = k;
    return s;
  }
  [[nodiscard]] std::uint64_t waited_ticks() const { return waited_ticks_; }

 private:
  static constexpr std::uint8_t kEot = 0x04;
  bool first_done_ = false;
  hal::Clock* clock_ = nullptr;
  std::int64_t release_us_ = 0;
  std::uint64_t waited_ticks_ = 0;
};
// QEMU 7.2 sometimes hands the guest no serial input at all (its main
// loop is not woken to poll stdin); the wait then ends, is counted (downlink_timeouts=1) and the
// test starts QEMU again, so a short wait is better than a long one.
constexpr std::uint32_t kAwaitDownlinkMs = 250;

void put_counter(LineWriter& w, const char* name, std::uint64_t v) {
  w.ch(' ');
  w.str(name);
  w.ch('=');
  w.u64(v);
}

int run_node(const char* path, int argc, char** argv) {
  app::NodeConfig config;
  FaultArg faults[sim::FaultSet::kCapacity];
  int nfaults = 0;
  const char* storage_path = nullptr;
  bool await_downlink = false;
  std::int64_t release_us = -1;
  for (int i = 0; i < argc; ++i) {
    if (eq(argv[i], "--no-self-test")) {
      config.self_test = false;
    } else if (eq(argv[i], "--storage") && i + 1 < argc) {
      storage_path = argv[++i];
    } else if (eq(argv[i], "--await-downlink")) {
      await_downlink = true;
    } else if (eq(argv[i], "--release-at") && i + 1 < argc) {
      const char* v = argv[++i];
      if (!parse_time(v, v + std::strlen(v), release_us) || release_us < 0) {
        sh::write0("node: bad --release-at\n");
        return 2;
      }
    } else if (eq(argv[i], "--fault") && i + 1 < argc) {
      if (nfaults >= static_cast<int>(sim::FaultSet::kCapacity) || !parse_fault(argv[++i], faults[nfaults])) {
        sh::write0("node: bad --fault\n");
        return 2;
      }
      ++nfaults;
    } else {
      sh::write0("node: unknown argument\n");
      return 2;
    }
  }

  cortexm::BinFile file;
  if (!file.open(path)) {
    sh::write0("node: cannot read the recording\n");
    return 3;
  }
  // The rig of sim::Rig("lsm6dsox+lis3mdl"), in the same construction order (the clock's
  // event order on ties is the order the sources were added).
  static sim::VirtualClock clock;
  static sim::VirtualBus bus;
  // One of the two storages, built in place (the microbit's 16 KiB RAM has no room for both).
  constexpr std::size_t kStorageBytes =
      sizeof(RamStorage) > sizeof(SemihostStorage) ? sizeof(RamStorage) : sizeof(SemihostStorage);
  alignas(RamStorage) alignas(SemihostStorage) static unsigned char storage_mem[kStorageBytes];
  hal::Storage* storage = nullptr;
  if (storage_path != nullptr) {
    auto* f = new (storage_mem) SemihostStorage();
    if (!f->open(storage_path)) {
      sh::write0("node: cannot open the storage file\n");
      return 3;
    }
    storage = f;
  } else {
    storage = new (storage_mem) RamStorage();
  }
  // Before anything runs on the sim clock: the wait leaves the simulation untouched.
  static AwaitedDownlink awaited;
  hal::ByteSource* downlink = &hal::cm::board::uart_rx();
  std::uint32_t downlink_timeouts = 0;
  if (await_downlink) {
    if (!awaited.await(static_cast<std::uint64_t>(kAwaitDownlinkMs) * (hal::cm::board::core_hz() / 1000u),
                       release_us >= 0 ? 2u : 1u))
      ++downlink_timeouts;
    downlink = &awaited;
  }
  static sim::Lsm6dsoxModel lsm(clock);
  static sim::Lis3mdlModel lis(clock);
  bus.attach(drivers::lsm6dsox::kAddrSa0Low, lsm);
  bus.attach(drivers::lis3mdl::kAddrSa1Low, lis);
  static drivers::Lsm6dsox imu(bus, clock, drivers::lsm6dsox::kAddrSa0Low);
  static drivers::Lis3mdl mag(bus, clock, drivers::lis3mdl::kAddrSa1Low);
  static sim::SimDataReady drdy(clock, lsm.data_ready_line());
  static hal::cm::board::UartSink sink;
  // Built in place, so a `reboot` command can build it anew (RAM state gone, storage kept).
  unsigned char* const node_mem = g_arena;
  app::Node* node = new (node_mem) app::Node(imu, mag, drdy, clock, sink, storage, config);
  static cortexm::BinReplay replay(clock, file, lsm, lis);
  sim::RegisterModel* models[2] = {&lsm, &lis};

  replay.prime();
  for (int i = 0; i < nfaults; ++i)
    if (!faults[i].relative) (void)models[faults[i].device]->faults().add(faults[i].fault);
  const hal::Status st = node->start();
  if (st != hal::Status::Ok) {
    if (node->startup().filter == hal::Status::Unsupported) {
      sh::write0("node: start-up refused: ");
      sh::write0(node->startup().filter_refusal);
      sh::write0("\n");
      return 4;
    }
    sh::write0("node: start-up failed\n");
    return 4;
  }
  const std::int64_t now = clock.now_us();
  const std::int64_t t0 = now < kReplayOriginUs ? kReplayOriginUs : (now / 1000 + 1) * 1000;
  node->set_time_origin(t0);
  for (int i = 0; i < nfaults; ++i) {
    if (!faults[i].relative) continue;
    sim::Fault g = faults[i].fault;
    g.from_us += t0;
    if (g.to_us != sim::kNever) g.to_us += t0;
    (void)models[faults[i].device]->faults().add(g);
  }
  if (await_downlink && release_us >= 0) awaited.release_at(&clock, t0 + release_us);
  replay.start(t0);
  lsm.data_ready_line().clear();
  clock.advance_to(t0);
  // Instructions per step (-icount shift=0), all of it and without the simulation's share.
  sim::g_sim_ticks = 0;
  const std::uint64_t run_start = hal::cm::cycles::ticks();
  std::uint32_t steps = 0;
  node->set_downlink(downlink);  // commands on the UART's RX
  std::uint32_t reboots = 0;
  std::uint64_t max_step_ticks = 0;  // the longest step, sim included
  // The steps that run a slice of a calibration fit (the fit running when the step began).
  // The last of them applies the result and sends the reply: its own figure (fit_end).
  std::uint32_t fit_steps = 0;
  std::uint64_t fit_max_ticks = 0, fit_ticks = 0, fit_slice_max_ticks = 0, fit_end_ticks = 0;
  while (!replay.done() || drdy.pending()) {
    const bool fitting = node->fit_running();
    const std::uint64_t step_start = hal::cm::cycles::ticks();
    const hal::Status s = node->step();
    (void)s;  // counted by the node
    const std::uint64_t step_ticks = hal::cm::cycles::ticks() - step_start;
    if (step_ticks > max_step_ticks) max_step_ticks = step_ticks;
    if (fitting) {
      ++fit_steps;
      fit_ticks += step_ticks;
      if (step_ticks > fit_max_ticks) fit_max_ticks = step_ticks;
      if (node->fit_running()) {
        if (step_ticks > fit_slice_max_ticks) fit_slice_max_ticks = step_ticks;
      } else if (step_ticks > fit_end_ticks) {
        fit_end_ticks = step_ticks;
      }
    }
    ++steps;
    if (node->reboot_requested()) {
      ++reboots;
      node->~Node();
      node = new (node_mem) app::Node(imu, mag, drdy, clock, sink, storage, config);
      (void)node->start();  // a failed restart shows in the flags of what follows
      node->set_time_origin(t0);
      node->set_downlink(downlink);
    }
  }
  const std::uint64_t run_ticks = hal::cm::cycles::ticks() - run_start;
  const std::uint64_t fw_ticks = run_ticks > sim::g_sim_ticks ? run_ticks - sim::g_sim_ticks : 0;
  file.close();

  const app::NodeCounters& c = node->counters();
  char buf[400];
  LineWriter w(buf, sizeof buf);
  w.str("node:");
  put_counter(w, "t0_us", static_cast<std::uint64_t>(t0));
  put_counter(w, "rows", replay.rows_played());
  put_counter(w, "lines", c.lines);
  put_counter(w, "drdy_edges", c.drdy_edges);
  put_counter(w, "drdy_timeouts", c.drdy_timeouts);
  put_counter(w, "imu_samples", c.imu_samples);
  put_counter(w, "imu_read_errors", c.imu_read_errors);
  put_counter(w, "mag_fresh", c.mag_fresh);
  put_counter(w, "mag_read_errors", c.mag_read_errors);
  put_counter(w, "bus_errors", node->bus_errors());
  put_counter(w, "recoveries", c.recoveries);
  put_counter(w, "recovery_failures", c.recovery_failures);
  put_counter(w, "fault_hits", lsm.faults().total_hits() + lis.faults().total_hits());
  put_counter(w, "cmd_acks", node->command_counters().acks);
  put_counter(w, "cmd_nacks", node->command_counters().nacks);
  put_counter(w, "reboots", reboots);
  put_counter(w, "rx_overflows", hal::cm::board::uart_rx_overflows());
  put_counter(w, "downlink_wait_ms", awaited.waited_ticks() / (hal::cm::board::core_hz() / 1000u));
  put_counter(w, "downlink_timeouts", downlink_timeouts);
  put_counter(w, "stack_used", hal::cm::stack_used());
  put_counter(w, "insn_per_step", steps > 0 ? hal::cm::cycles::icount_instructions(run_ticks) / steps : 0);
  put_counter(w, "insn_max_step", hal::cm::cycles::icount_instructions(max_step_ticks));
  put_counter(w, "insn_per_step_firmware", steps > 0 ? hal::cm::cycles::icount_instructions(fw_ticks) / steps : 0);
  w.ch('\n');
  say(w);
  // The steps that ran a slice of a fit, on a line of their own (the node: line is compared
  // field by field with the host's).
  LineWriter f(buf, sizeof buf);
  f.str("node-fit:");
  put_counter(f, "fit_steps", fit_steps);
  put_counter(f, "insn_fit_steps", hal::cm::cycles::icount_instructions(fit_ticks));
  put_counter(f, "insn_max_fit_step", hal::cm::cycles::icount_instructions(fit_max_ticks));
  put_counter(f, "insn_max_fit_slice", hal::cm::cycles::icount_instructions(fit_slice_max_ticks));
  put_counter(f, "insn_fit_end_step", hal::cm::cycles::icount_instructions(fit_end_ticks));
  f.ch('\n');
  say(f);
  return file.failed() ? 3 : 0;
}

// --- direct core replay -------------------------------------------------------------------
/// The one float core of the image, shared by the replay and the benchmark (one mode runs per
/// invocation; the microbit's 16 KiB RAM has no room for two), rebuilt on the given settings
/// before each use.
marg::Agof& float_core(const marg::AgofSettings& settings = marg::AgofSettings::product_default()) {
  marg::Agof& agof = cores().agof;
  agof = marg::Agof(settings);
  return agof;
}

int run_float(const char* path) {
  cortexm::BinFile file;
  if (!file.open(path)) return 3;
  marg::Agof& agof = float_core();
  hal::cm::board::UartSink sink;
  cortexm::rec::Row r;
  std::uint32_t i = 0;
  char line[96];
  while (file.next(r)) {
    const marg::UpdateStatus st = agof.update(cortexm::to_sample(r));
    const marg::Quat& q = agof.orientation();
    const std::uint32_t q4[4] = {cortexm::float_bits(q[0]), cortexm::float_bits(q[1]),
                                 cortexm::float_bits(q[2]), cortexm::float_bits(q[3])};
    const std::size_t n = cortexm::format_core_line(line, sizeof line, i++, st, agof.diagnostics().flags, q4);
    (void)sink.write(hal::ConstBytes(reinterpret_cast<const std::uint8_t*>(line), n));
  }
  return file.failed() ? 3 : 0;
}

#if MARG_CM_FIXED
int run_fixed(const char* path) {
  cortexm::BinFile file;
  if (!file.open(path)) return 3;
  marg::AgofFixed& core = cores().fixed;
  hal::cm::board::UartSink sink;
  cortexm::rec::Row r;
  std::uint32_t i = 0;
  char line[96];
  while (file.next(r)) {
    const marg::UpdateStatus st = core.update(marg::to_fixed(cortexm::to_sample(r)));
    const marg::QuatQ30& q = core.orientation();
    const std::uint32_t q4[4] = {static_cast<std::uint32_t>(q[0]), static_cast<std::uint32_t>(q[1]),
                                 static_cast<std::uint32_t>(q[2]), static_cast<std::uint32_t>(q[3])};
    const std::size_t n = cortexm::format_core_line(line, sizeof line, i++, st, core.diagnostics().flags, q4);
    (void)sink.write(hal::ConstBytes(reinterpret_cast<const std::uint8_t*>(line), n));
  }
  return file.failed() ? 3 : 0;
}
#endif

// --- bench ----------------------------------------------------------------------------------
/// Mean instructions per update over the first n rows flagged as movement (after every earlier
/// row has been through the core, so the state is the one a run has there). Each update is
/// timed alone; the timer's own cost (an empty window) is subtracted.
struct BenchResult {
  std::uint32_t updates = 0;
  std::uint64_t ticks = 0;
};

template <typename Core, typename Convert>
BenchResult bench_core(const char* path, Core& core, Convert convert, std::uint32_t n) {
  BenchResult res;
  cortexm::BinFile file;
  if (!file.open(path)) return res;
  cortexm::rec::Row r;
  while (res.updates < n && file.next(r)) {
    const auto s = convert(r);
    const std::uint64_t a = hal::cm::cycles::ticks();
    const marg::UpdateStatus st = core.update(s);
    const std::uint64_t b = hal::cm::cycles::ticks();
    (void)st;
    if (r.movement()) {
      res.ticks += b - a;
      ++res.updates;
    }
  }
  file.close();
  return res;
}

/// 2k instructions (k ≥ 1): a loop of known length, as calibration_line()'s.
void spin(std::uint32_t k) {
#if defined(__ARM_ARCH_6M__)
  __asm volatile("1: sub %0, #1\n   bne 1b\n" : "+l"(k) : : "cc");
#else
  __asm volatile("1: subs %0, %0, #1\n   bne 1b\n" : "+l"(k) : : "cc");
#endif
}

std::uint64_t empty_window_ticks(std::uint32_t n) {
  // A timer read is quantised to a tick (40 instructions on mps2, 62.5 on the micro:bit), so n
  // windows of one length that all start at the same phase of the tick read the same whole
  // number of ticks, up to a tick off the overhead, and every count of the run moves with it
  // (it depended on the image's layout). Each window here starts after a spin of another
  // length (2–1000 instructions), which spreads the start over the phases: the mean is then
  // the overhead. The updates' own windows start at varying phases already.
  std::uint64_t sum = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    spin(1 + i % 500);
    const std::uint64_t a = hal::cm::cycles::ticks();
    __asm volatile("" ::: "memory");
    const std::uint64_t b = hal::cm::cycles::ticks();
    sum += b - a;
  }
  return sum;
}

void report(hal::cm::board::UartSink& sink, const char* core, const BenchResult& r, std::uint64_t empty) {
  char buf[200];
  LineWriter w(buf, sizeof buf);
  const std::uint64_t insn = hal::cm::cycles::icount_instructions(r.ticks > empty ? r.ticks - empty : 0);
  w.str("bench,");
  w.str(hal::cm::board::name());
  w.ch(',');
  w.str(core);
  w.ch(',');
  w.u64(r.updates);
  w.ch(',');
  w.u64(r.updates > 0 ? (insn + r.updates / 2) / r.updates : 0);
  w.ch('\n');
  (void)sink.write(hal::ConstBytes(reinterpret_cast<const std::uint8_t*>(buf), w.size()));
}

/// Check of the tick → instruction conversion: a loop of known length (2 instructions per
/// iteration: subs + bne) must read as that many instructions.
void calibration_line(hal::cm::board::UartSink& sink) {
  constexpr std::uint32_t kIter = 1000000;
  std::uint32_t k = kIter;
  const std::uint64_t a = hal::cm::cycles::ticks();
#if defined(__ARM_ARCH_6M__)
  // GCC writes ARMv6-M code in divided syntax, where the 16-bit SUB sets the flags.
  __asm volatile("1: sub %0, #1\n   bne 1b\n" : "+l"(k) : : "cc");
#else
  __asm volatile("1: subs %0, %0, #1\n   bne 1b\n" : "+l"(k) : : "cc");
#endif
  const std::uint64_t b = hal::cm::cycles::ticks();
  char buf[120];
  LineWriter w(buf, sizeof buf);
  w.str("calibration,");
  w.str(hal::cm::board::name());
  w.str(",expected=");
  w.u64(2ull * kIter);
  w.str(",measured=");
  w.u64(hal::cm::cycles::icount_instructions(b - a));
  w.ch('\n');
  (void)sink.write(hal::ConstBytes(reinterpret_cast<const std::uint8_t*>(buf), w.size()));
}

int run_bench(const char* path, std::uint32_t n) {
  hal::cm::board::UartSink sink;
  calibration_line(sink);
  const std::uint64_t empty = empty_window_ticks(n);
  marg::Agof& agof = float_core();
  const BenchResult rf = bench_core(path, agof, [](const cortexm::rec::Row& r) { return cortexm::to_sample(r); }, n);
  if (rf.updates == 0) return 3;
  report(sink, "agof-float", rf, empty);
  // The same core without the online hard-iron estimate (the fixed core's default): its cost.
  const BenchResult rn = bench_core(path, float_core(marg::AgofSettings::product_default_fixed()),
                                    [](const cortexm::rec::Row& r) { return cortexm::to_sample(r); }, n);
  report(sink, "agof-float-no-mag-offset", rn, empty);
#if MARG_CM_FIXED
  marg::AgofFixed& fixed = cores().fixed;
  const BenchResult rq = bench_core(
      path, fixed, [](const cortexm::rec::Row& r) { return marg::to_fixed(cortexm::to_sample(r)); }, n);
  report(sink, "agof-fixed", rq, empty);
#endif
  // The in-run baseline: Madgwick's MARG gradient-descent filter as x-io's MadgwickAHRS.c runs
  // it (marg::Gda, GdaSettings::xio() without the plausibility screen: baseline_gda()), the same
  // rows through the same harness.
  marg::Gda& gda = cores().gda;
  const BenchResult rg = bench_core(path, gda, [](const cortexm::rec::Row& r) { return cortexm::to_sample(r); }, n);
  report(sink, "gda-xio", rg, empty);
  char buf[120];
  LineWriter w(buf, sizeof buf);
  w.str("bench: stack_used=");
  w.u64(hal::cm::stack_used());
  w.ch('\n');
  say(w);
  return 0;
}

// --- calibration bench -------------------------------------------------------------------
/// Instructions per call of a calibration accumulator: each call timed alone (the empty
/// window's cost subtracted), mean and largest.
struct CallStats {
  std::uint64_t sum = 0, max = 0;
  std::uint32_t calls = 0;
  void add(std::uint64_t ticks, std::uint64_t empty) {
    const std::uint64_t t = ticks > empty ? ticks - empty : 0;
    sum += t;
    if (t > max) max = t;
    ++calls;
  }
};

/// "TAG,MACHINE,WHAT,calls,mean,largest[,stage]": a CallStats as a line (stage < 0: none).
void stats_line(hal::cm::board::UartSink& sink, const char* tag, const char* what, const CallStats& c, int stage) {
  char buf[160];
  LineWriter w(buf, sizeof buf);
  w.str(tag);
  w.ch(',');
  w.str(hal::cm::board::name());
  w.ch(',');
  w.str(what);
  w.ch(',');
  w.u64(c.calls);
  w.ch(',');
  const std::uint64_t insn = hal::cm::cycles::icount_instructions(c.sum);
  w.u64(c.calls > 0 ? (insn + c.calls / 2) / c.calls : 0);
  w.ch(',');
  w.u64(hal::cm::cycles::icount_instructions(c.max));
  if (stage >= 0) {
    w.ch(',');
    w.u64(static_cast<std::uint64_t>(stage));
  }
  w.ch('\n');
  (void)sink.write(hal::ConstBytes(reinterpret_cast<const std::uint8_t*>(buf), w.size()));
}

void calbench_line(hal::cm::board::UartSink& sink, const char* what, const CallStats& c) {
  stats_line(sink, "calbench", what, c, -1);
}

/// A fit run in slices of the node's budget (fit_step with MARG_NODE_FIT_UNITS), each call
/// timed alone: "calslice,..." with the stage the largest call began in.
template <typename Calibrator, typename Work>
void time_slices(hal::cm::board::UartSink& sink, const char* what, const Calibrator& cal, Work& work,
                 std::uint64_t empty) {
  cal.fit_begin(work);
  CallStats st;
  std::uint8_t at = 0;
  for (bool done = false; !done;) {
    const std::uint8_t stage = work.stage;
    const std::uint64_t a = hal::cm::cycles::ticks();
    done = cal.fit_step(work, MARG_NODE_FIT_UNITS);
    const std::uint64_t t = hal::cm::cycles::ticks() - a;
    if (t > st.max + empty) at = stage;
    st.add(t, empty);
  }
  stats_line(sink, "calslice", what, st, at);
}

void calfit_line(hal::cm::board::UartSink& sink, const char* what, std::uint64_t ticks, std::size_t stack,
                 const char* outcome, std::size_t result_bytes) {
  char buf[200];
  LineWriter w(buf, sizeof buf);
  w.str("calfit,");
  w.str(hal::cm::board::name());
  w.ch(',');
  w.str(what);
  w.ch(',');
  w.u64(hal::cm::cycles::icount_instructions(ticks));
  w.ch(',');
  w.u64(stack);
  w.ch(',');
  w.u64(result_bytes);
  w.ch(',');
  w.str(outcome);
  w.ch('\n');
  (void)sink.write(hal::ConstBytes(reinterpret_cast<const std::uint8_t*>(buf), w.size()));
}

/// The chip errors of tests/commands/e2e_calibration.sh, applied to the recording's true
/// values outside the timed windows: u = A·m + b for the magnetometer, gyro offsets, the
/// accelerometer's offset and scale.
struct Distorted {
  calib::V3 gyr, acc, mag;
};
Distorted distort(const cortexm::rec::Row& r) {
  static const double kA[9] = {1.08, 0.05, -0.04, 0.05, 0.92, 0.03, -0.04, 0.03, 1.05};
  static const double kB[3] = {25.0, -40.0, 15.0};
  static const double kGyrDps[3] = {8.0, -7.0, 6.0};
  static const double kAccOff[3] = {0.3, -0.3, 0.3};
  static const double kAccScale[3] = {1.02, 0.98, 1.02};
  Distorted d;
  for (int i = 0; i < 3; ++i) {
    double m = kB[i];
    for (int j = 0; j < 3; ++j) m += kA[3 * i + j] * r.mag[j];
    d.mag[i] = static_cast<float>(m);
    d.gyr[i] = static_cast<float>(r.gyr[i] + kGyrDps[i] * 0.017453292519943295);
    d.acc[i] = static_cast<float>(r.acc[i] * kAccScale[i] + kAccOff[i]);
  }
  return d;
}

/// Over marg-scenario's `calibration` motion (still 0-4 s, six faces 4-35 s, tumble 37-85 s):
/// the gyro accumulator on the still period (3 s window), the accelerometer's on the faces,
/// the magnetometer's on the tumble (fresh magnetometer samples only, with the accelerometer),
/// then each fit once, with its stack measured by painting. Sizes are sizeof.
int run_calbench(const char* path) {
  hal::cm::board::UartSink sink;
  constexpr std::uint32_t kEmptyN = 1000;
  const std::uint64_t empty = empty_window_ticks(kEmptyN) / kEmptyN;
  CalBenchSet* set = new (g_arena) CalBenchSet();
  calib::GyroCalibrator& gyro = set->gyro;
  calib::AccCalibrator& acc = set->acc;
  calib::MagCalibrator& mag = set->mag;
  CallStats sg, sa, sm;
  cortexm::BinFile file;
  if (!file.open(path)) return 3;
  cortexm::rec::Row r;
  std::uint32_t rows = 0;
  while (file.next(r)) {
    ++rows;
    const Distorted d = distort(r);
    const auto t = static_cast<std::uint64_t>(r.t_us);
    if (r.t_us >= 500000 && !gyro.done()) {
      const std::uint64_t a = hal::cm::cycles::ticks();
      (void)gyro.add(t, d.gyr, d.acc, r.mag_fresh() ? &d.mag : nullptr);
      sg.add(hal::cm::cycles::ticks() - a, empty);
    }
    if (r.t_us >= 3800000 && r.t_us < 36100000) {
      const std::uint64_t a = hal::cm::cycles::ticks();
      (void)acc.add(t, d.acc, d.gyr);
      sa.add(hal::cm::cycles::ticks() - a, empty);
    }
    if (r.t_us >= 36300000 && r.t_us < 86100000 && r.mag_fresh()) {
      const std::uint64_t a = hal::cm::cycles::ticks();
      mag.add(d.mag, &d.acc);
      sm.add(hal::cm::cycles::ticks() - a, empty);
    }
  }
  file.close();
  if (rows == 0 || file.failed()) return 3;
  calbench_line(sink, "gyro-still", sg);
  calbench_line(sink, "acc-six-pose", sa);
  calbench_line(sink, "mag-bins-sums", sm);

  char out[120];
  {
    hal::cm::stack_repaint();
    const std::size_t base = hal::cm::stack_used();
    const std::uint64_t a = hal::cm::cycles::ticks();
    const calib::GyroResult g = gyro.result();
    const std::uint64_t b = hal::cm::cycles::ticks();
    const std::size_t used = hal::cm::stack_used();
    LineWriter w(out, sizeof out);
    w.str(g.ok() ? "ok" : calib::to_string(g.refusal));
    calfit_line(sink, "gyro-result", b - a - empty, used > base ? used - base : 0, w.c_str(), sizeof g);
  }
  {
    hal::cm::stack_repaint();
    const std::size_t base = hal::cm::stack_used();
    const std::uint64_t a = hal::cm::cycles::ticks();
    const calib::AccResult f = acc.fit();
    const std::uint64_t b = hal::cm::cycles::ticks();
    const std::size_t used = hal::cm::stack_used();
    LineWriter w(out, sizeof out);
    w.str(f.ok() ? "ok" : calib::to_string(f.refusal));
    w.str(" poses=");
    w.u64(static_cast<std::uint64_t>(f.poses));
    calfit_line(sink, "acc-fit", b - a - empty, used > base ? used - base : 0, w.c_str(), sizeof f);
  }
  {
    hal::cm::stack_repaint();
    const std::size_t base = hal::cm::stack_used();
    const std::uint64_t a = hal::cm::cycles::ticks();
    const calib::MagResult f = mag.fit();
    const std::uint64_t b = hal::cm::cycles::ticks();
    const std::size_t used = hal::cm::stack_used();
    LineWriter w(out, sizeof out);
    w.str(f.ok() ? "ok" : calib::to_string(f.refusal));
    w.str(" points=");
    w.u64(f.points);
    w.str(f.from_sums ? " from_sums" : " from_bins");
    w.str(" hard_mUT=");
    for (int k = 0; k < 3; ++k) {
      if (k > 0) w.ch(';');
      w.i64(static_cast<std::int64_t>(f.hard_iron_uT[k] * 1000.0f));
    }
    calfit_line(sink, "mag-fit", b - a - empty, used > base ? used - base : 0, w.c_str(), sizeof f);
  }
  // The fits in slices, as the node runs them (fit_step with the node's budget per call).
  time_slices(sink, "mag-fit-slices", mag, set->mag_work, empty);
  time_slices(sink, "acc-fit-slices", acc, set->acc_work, empty);
  char buf[200];
  LineWriter w(buf, sizeof buf);
  w.str("calsize,");
  w.str(hal::cm::board::name());
  w.str(",gyro=");
  w.u64(sizeof(calib::GyroCalibrator));
  w.str(",acc=");
  w.u64(sizeof(calib::AccCalibrator));
  w.str(",acc_work=");
  w.u64(sizeof(calib::AccFitWork));
  w.str(",mag=");
  w.u64(sizeof(calib::MagCalibrator));
  w.str(",mag_work=");
  w.u64(sizeof(calib::MagFitWork));
  w.str(",node=");
  w.u64(sizeof(app::Node));
  w.str(",stack_total=");
  w.u64(hal::cm::stack_used());
  w.str(",stack_reserved=");
  w.u64(hal::cm::stack_size());
  w.ch('\n');
  (void)sink.write(hal::ConstBytes(reinterpret_cast<const std::uint8_t*>(buf), w.size()));
  return 0;
}

}  // namespace

int main() {
  hal::cm::board::init();
  hal::cm::cycles::start(hal::cm::board::core_hz());
  split_cmdline();
  // argv[0] is the program name QEMU passes first.
  if (g_argc < 3) {
    sh::write0("usage: marg MODE REC.bin [...]  (MODE node|fixed|float|bench|calbench)\n");
    return 2;
  }
  const char* mode = g_argv[1];
  const char* path = g_argv[2];
  if (eq(mode, "node")) return run_node(path, g_argc - 3, g_argv + 3);
  if (eq(mode, "float")) return run_float(path);
#if MARG_CM_FIXED
  if (eq(mode, "fixed")) return run_fixed(path);
#endif
  if (eq(mode, "calbench")) return run_calbench(path);
  if (eq(mode, "bench")) {
    std::uint32_t n = 2000;
    if (g_argc > 3 && !parse_uint(g_argv[3], g_argv[3] + std::strlen(g_argv[3]), 1000000u, n)) return 2;
    return run_bench(path, n);
  }
  sh::write0("unknown mode\n");
  return 2;
}
