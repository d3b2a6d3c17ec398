// The node application: start-up (probe, configure, self-test, calibration from storage)
// and the sample-driven loop (wait data ready → read → calibrate → AGOF → output frame:
// binary (docs/protocol.md) or a text line, chosen by NodeConfig::output), with
// recovery of chips that fail or reset themselves. Written only against the HAL and the
// driver roles, so the same code runs in simulation, on Linux and on the MCU.
// Firmware code: no heap, no exceptions, fixed sizes.
#pragma once

#include <cstdint>

#include "app/calibration.hpp"
#include "calib/acc.hpp"
#include "calib/gyro.hpp"
#include "calib/mag.hpp"
#include "drivers/sensor.hpp"
#include "hal/byte_sink.hpp"
#include "hal/byte_source.hpp"
#include "hal/clock.hpp"
#include "hal/data_ready.hpp"
#include "hal/storage.hpp"
#include "app/node_filter.hpp"
#include "marg/agof.hpp"
#include "proto/command.hpp"

namespace app {

/// Output flag bits above marg::flag's 16 (see line_format.hpp and docs/protocol.md).
namespace nflag {
constexpr std::uint32_t kNotInitialised = 1u << 16;  ///< filter not initialised: q meaningless
constexpr std::uint32_t kImuReadFailed = 1u << 17;   ///< no sample this cycle: q held
constexpr std::uint32_t kMagReadFailed = 1u << 18;   ///< magnetometer read failed: last value, stale
constexpr std::uint32_t kMagAbsent = 1u << 19;       ///< magnetometer not initialised
constexpr std::uint32_t kSelfTestFailed = 1u << 20;  ///< a chip failed its start-up self-test
constexpr std::uint32_t kUncalibrated = 1u << 21;    ///< no valid calibration in storage
constexpr std::uint32_t kRecovered = 1u << 22;       ///< a chip was re-initialised before this sample
constexpr std::uint32_t kDrdyTimeout = 1u << 23;     ///< sample polled after a data-ready timeout
constexpr std::uint32_t kStuck = 1u << 24;           ///< a chip's outputs look stuck
constexpr std::uint32_t kNotAdvanced = 1u << 25;     ///< the filter did not advance (bad time ...)
constexpr std::uint32_t kMissedEdges = 1u << 26;     ///< data-ready edges were dropped before this one
/// A chip clipped: an axis at a full-scale count, or the magnetometer's overflow flag. The
/// clipped accelerometer / magnetometer reading is kept out of the filter (core flag
/// kAccInvalid / kMagInvalid); a clipped gyro is integrated as read, flagged kGyroSaturated.
constexpr std::uint32_t kSaturated = 1u << 27;
constexpr std::uint32_t kMagOverrun = 1u << 28;      ///< the magnetometer overwrote a conversion before it was read
/// FIFO mode: IMU samples were lost before this one (the chip's FIFO overflowed while the node
/// was late); the filter's Δt spans the gap. Counted in NodeCounters::fifo_lost.
constexpr std::uint32_t kGap = 1u << 29;
}  // namespace nflag

/// What the node sends per sample; chosen at start-up (a setting, not a runtime command).
enum class OutputFormat : std::uint8_t {
  Binary,  ///< COBS-framed, CRC-checked frames (docs/protocol.md); the default
  Text,    ///< one CSV line per sample (line_format.hpp), for a plain serial monitor
};

struct OutputConfig {
  OutputFormat format = OutputFormat::Binary;
  std::uint8_t node_id = 1;  ///< tells nodes apart at a receiver that hears several
  bool raw_block = false;    ///< binary: add acc/gyro/mag as read (18 bytes more per frame)
  bool bias_block = false;   ///< binary: add the gyro bias in use (6 bytes more per frame)
};

#ifndef MARG_NODE_FIT_UNITS
#define MARG_NODE_FIT_UNITS 2000u
#endif

struct NodeConfig {
  OutputConfig output{};
#ifdef MARG_NODE_FIXED_CORE
  marg::AgofSettings filter = marg::AgofSettings::product_default_fixed();  // float-only options off
#else
  marg::AgofSettings filter = marg::AgofSettings::product_default();
#endif
  std::uint32_t drdy_timeout_us = 20000;  ///< ~6 periods at 285 Hz
  std::uint32_t check_every = 256;        ///< samples between configuration read-backs
  std::uint32_t fail_limit = 3;           ///< consecutive failures that trigger a check
  int probe_attempts = 3;
  std::uint32_t probe_retry_us = 10000;
  bool self_test = true;
  bool pass_ranges_to_filter = true;      ///< chip full scales → filter saturation flags
  /// Read the accelerometer/gyro through its FIFO (ImuDriver::read_fifo): every sample
  /// batched while the node was late is fed to the filter in order, with its own time. Off:
  /// one sample per data-ready edge from the output registers. A driver without a FIFO
  /// leaves it off (StartupReport::fifo = Unsupported).
  bool fifo = false;
  /// Work per step of a calibration fit that runs (`cal mag stop`, `cal acc stop`), in the
  /// units of calib::MagCalibrator::fit_step (about one double-precision operation each):
  /// the fit goes on a slice per step while the node keeps sampling. A target sets it so
  /// that a slice plus its normal step stays within a sample period (cortexm.cmake,
  /// docs/cortexm-bench.md).
  std::uint32_t fit_units_per_step = MARG_NODE_FIT_UNITS;
};

struct NodeCounters {
  std::uint32_t lines = 0;              ///< frames or lines sent (= last seq + 1)
  std::uint32_t bytes_sent = 0;         ///< bytes handed to the sink successfully
  std::uint32_t drdy_edges = 0;
  std::uint32_t drdy_timeouts = 0;      ///< waits that saw no edge (missed data ready)
  std::uint32_t drdy_dropped = 0;       ///< edges overwritten before they were served
  std::uint32_t imu_samples = 0;        ///< good IMU reads
  std::uint32_t imu_not_ready = 0;
  std::uint32_t imu_read_errors = 0;
  std::uint32_t mag_fresh = 0;
  std::uint32_t mag_stale = 0;
  std::uint32_t mag_read_errors = 0;
  std::uint32_t stuck = 0;
  std::uint32_t config_checks = 0;
  std::uint32_t config_mismatches = 0;
  std::uint32_t recoveries = 0;         ///< successful re-initialisations after start-up
  std::uint32_t recovery_failures = 0;
  std::uint32_t sink_errors = 0;
  std::uint32_t filter_not_advanced = 0;
  std::uint32_t gyro_saturated = 0;     ///< IMU samples with a gyro axis at a full-scale count
  std::uint32_t acc_saturated = 0;      ///< IMU samples whose accelerometer was kept out (clipped)
  std::uint32_t mag_overflow = 0;       ///< fresh magnetometer conversions kept out (overflow / clipped)
  std::uint32_t mag_overrun = 0;        ///< fresh conversions after an overwritten one
  // FIFO mode (NodeConfig::fifo).
  std::uint32_t fifo_reads = 0;         ///< read_fifo calls that returned samples
  std::uint32_t fifo_backlog = 0;       ///< samples read beyond the newest one of their step: what one read per edge loses
  std::uint32_t fifo_lost = 0;          ///< samples the chip converted that never came out (FIFO overflow), from the time gaps
  std::uint32_t fifo_gaps = 0;          ///< samples flagged kGap (one per loss)
  std::uint32_t fifo_duplicates = 0;    ///< samples not newer than the last one fed (chip time): dropped
  std::uint32_t fifo_stuck_dropped = 0; ///< samples the stuck detector flagged: not fed
};

/// The command channel's counters (docs/protocol.md section 11): every downlink chunk that
/// was no good command is counted by its reason.
struct CommandCounters {
  std::uint32_t bytes = 0;        ///< downlink bytes read
  std::uint32_t frames = 0;       ///< good command frames
  std::uint32_t lines = 0;        ///< text command lines
  std::uint32_t acks = 0;
  std::uint32_t nacks = 0;        ///< = sum of by_reason[1..]
  std::uint32_t by_reason[proto::kReasonCount] = {};
  std::uint32_t replies_sent = 0;
  std::uint32_t replies_failed = 0;  ///< the sink refused a reply
  std::uint32_t source_errors = 0;   ///< the byte source reported an error
};

/// Bits of a sample's flags that report an event (not a state): a sample that is not sent
/// (stream off, decimation) passes them on to the next frame that is.
constexpr std::uint32_t kEventFlags = nflag::kImuReadFailed | nflag::kMagReadFailed | nflag::kRecovered |
                                      nflag::kDrdyTimeout | nflag::kStuck | nflag::kNotAdvanced |
                                      nflag::kMissedEdges | nflag::kGap;

/// What the node knows about the calibration it applies.
enum class CalState : std::uint8_t {
  None,     ///< identity: nothing stored, nothing computed
  Stored,   ///< loaded from storage or just written there
  Unsaved,  ///< computed or changed since: `cal store` keeps it
};

struct StartupReport {
  hal::Status imu_init = hal::Status::NotReady;
  hal::Status imu_self_test = hal::Status::NotReady;
  hal::Status mag_init = hal::Status::NotReady;
  hal::Status mag_self_test = hal::Status::NotReady;
  hal::Status calibration = hal::Status::NotReady;
  /// Unsupported when the filter cannot run these settings (start() refused, chips untouched);
  /// filter_refusal then names the reason.
  hal::Status filter = hal::Status::NotReady;
  const char* filter_refusal = nullptr;
  /// NodeConfig::fifo asked: Ok when the driver batches, Unsupported when it cannot (then
  /// the node reads one sample per edge). NotReady when not asked.
  hal::Status fifo = hal::Status::NotReady;
};

class TextWriter;

/// CRC-32 of the filter settings, field by field: `info` reports it.
[[nodiscard]] std::uint32_t settings_digest(const marg::AgofSettings& s);

class Node {
 public:
  Node(drivers::ImuDriver& imu, drivers::MagDriver& mag, hal::DataReady& drdy, hal::Clock& clock,
       hal::ByteSink& sink, hal::Storage* storage, const NodeConfig& config = {});

  /// Ok when the accelerometer/gyro is up. A magnetometer that does not come up is retried
  /// every check interval (the filter waits for it to initialise). Unsupported, before any
  /// chip is touched, when the filter cannot run config.filter (startup().filter_refusal says
  /// why): a node that would only ever stream "not initialised" does not start.
  hal::Status start();
  /// One data-ready cycle. Ok: a line was sent (possibly flagged) or the sample was held back
  /// (stream off, decimation); Timeout / NotReady: no sample this cycle (counted); a sink
  /// failure is counted and returned. Then at most kDownlinkBytesPerStep downlink bytes are
  /// read and at most one command is handled (bounded work per sample).
  hal::Status step();

  /// The command channel's input (nullptr: none). Replies go to the stream's sink.
  void set_downlink(hal::ByteSource* source) { downlink_ = source; }
  static constexpr std::size_t kDownlinkBytesPerStep = 64;
  [[nodiscard]] const CommandCounters& command_counters() const { return cmd_; }
  /// `reboot` was acknowledged: the target restarts the node (MCU: a system reset; node-sim
  /// and node-linux: start() again) and calls clear_reboot().
  [[nodiscard]] bool reboot_requested() const { return reboot_; }
  void clear_reboot() { reboot_ = false; }
  [[nodiscard]] bool streaming() const { return streaming_; }
  [[nodiscard]] CalState cal_state() const { return cal_state_; }
  /// A calibration fit runs (`cal mag stop` / `cal acc stop` came; its reply not yet sent).
  [[nodiscard]] bool fit_running() const {
    return session_ == CalSession::MagFit || session_ == CalSession::AccFit;
  }
  /// Node time, µs: data-ready time − origin (what the frames carry, unwrapped).
  [[nodiscard]] std::int64_t node_time_us() { return clock_.now_us() - time_origin_us_; }

  [[nodiscard]] const NodeCounters& counters() const { return counters_; }
  [[nodiscard]] const StartupReport& startup() const { return report_; }
  [[nodiscard]] const NodeFilter& filter() const { return agof_; }
  [[nodiscard]] const Calibration& calibration() const { return cal_; }
  [[nodiscard]] bool mag_up() const { return mag_up_; }
  [[nodiscard]] bool fifo_on() const { return fifo_on_; }
  /// Calls of read_fifo per step at most: a full LSM6DSOX FIFO (170 samples) or ICM-20948
  /// FIFO (341 samples) is read out in one step.
  static constexpr std::uint32_t kMaxFifoCallsPerStep = 24;
  /// Bus errors summed over both drivers.
  [[nodiscard]] std::uint32_t bus_errors() const;
  /// Time stamps go out as (data-ready time − origin), µs: a target sets the origin to the
  /// start of its stream (the simulation: the recording start). Default 0.
  void set_time_origin(std::int64_t origin_us) { time_origin_us_ = origin_us; }

 private:
  hal::Status bring_up_imu();
  hal::Status bring_up_mag();
  void check_imu(bool force);
  void check_mag(bool force);
  hal::Status step_sample();
  hal::Status step_fifo();
  /// Waits for the data-ready edge: its time (or now, after a time-out) and the flags it sets.
  hal::Status wait_edge(std::int64_t& t_us, std::uint32_t& flags);
  /// One magnetometer read; the flags and counters it sets (mag_force: re-check the chip).
  drivers::MagReading read_mag(std::uint32_t& flags, bool& mag_force);
  /// One IMU sample through calibration and the filter, then its frame.
  hal::Status feed(std::int64_t t_us, std::uint32_t flags, const drivers::ImuReading& imu, bool imu_ok,
                   const drivers::MagReading& mag);
  hal::Status send(std::int64_t t_us, std::uint32_t flags, const drivers::ImuReading& imu,
                   const drivers::MagReading& mag);
  // The command channel (node_commands.cpp).
  void poll_commands();
  /// false: the reply is deferred (a calibration window answers when it is complete).
  bool handle(const proto::Command& c, proto::Reply& r);
  void nack(proto::Reply& r, proto::Reason why, const char* text);
  void send_reply(proto::Reply& r, bool text);
  [[nodiscard]] bool allowed_during_calibration(proto::Op op) const;
  // Calibration sessions (node_cal.cpp): cal gyro / mag / acc.
  [[nodiscard]] bool cal_busy() const;
  [[nodiscard]] bool cal_allows(proto::Op op) const;
  /// MagFit / AccFit: `stop` came and the fit runs, a slice per step (step_fit()).
  enum class CalSession : std::uint8_t { None, Gyro, Mag, MagFit, Acc, AccFit };
  enum class CalOutcome : std::uint8_t { Fields, Answered, Deferred };
  /// A cal gyro/mag/acc op: Fields (ack, its fields appended to w), Answered (r set, e.g. a
  /// nack) or Deferred (the reply comes later).
  CalOutcome handle_cal(const proto::Command& c, proto::Reply& r, TextWriter& w);
  /// `cal set KEY V...`: a calibration part from the PC (marg-ctl --send).
  CalOutcome set_cal(const proto::Command& c, proto::Reply& r);
  /// While a gyro window runs the downlink waits in its buffer (the reply comes first).
  [[nodiscard]] bool cal_holds_downlink() const { return session_ == CalSession::Gyro; }
  void feed_calibration(std::int64_t t_us, const drivers::ImuReading& imu, const drivers::MagReading& mag);
  void finish_gyro();
  /// The command's reply comes later (`cal gyro`'s window, a fit's slices): the session goes
  /// on as `next`, and the reply keeps the command's id and form for end_session().
  CalOutcome defer_reply(CalSession next, proto::Reply& r);
  /// The session is over: its deferred reply, addressed (the `stop`'s or `cal gyro`'s id).
  proto::Reply end_session();
  /// Sends a deferred reply whose text w holds, in the form its command came in.
  void send_deferred(proto::Reply& r, const TextWriter& w);
  /// A fit that runs: its slice for this step; the deferred `stop` reply once it is over.
  void step_fit();
  void finish_mag(const calib::MagResult& f);
  void finish_acc(const calib::AccResult& f);
  /// A new calibration part is in use: state, time, and the filter started again on it.
  void apply_calibration(std::uint32_t part);

  drivers::ImuDriver& imu_;
  drivers::MagDriver& mag_;
  hal::DataReady& drdy_;
  hal::Clock& clock_;
  hal::ByteSink& sink_;
  hal::Storage* storage_;
  NodeConfig config_;
  NodeFilter agof_;
  Calibration cal_{};
  NodeCounters counters_{};
  StartupReport report_{};
  drivers::MagReading last_mag_{};
  std::uint32_t seq_ = 0;
  std::uint32_t since_check_ = 0;
  std::uint32_t imu_fail_streak_ = 0;
  std::uint32_t mag_fail_streak_ = 0;
  std::uint32_t sticky_flags_ = 0;   ///< start-up outcome carried on every line
  std::uint32_t pending_flags_ = 0;  ///< reported once, on the next line
  std::int64_t time_origin_us_ = 0;
  bool need_delimiter_ = true;  ///< binary: a 0x00 before the next frame (stream start, after a failed write)
  bool mag_up_ = false;
  // FIFO mode: what the last fed sample was, for the next batch's times and gaps.
  bool fifo_on_ = false;
  bool fifo_have_last_ = false;
  std::int64_t fifo_last_t_us_ = 0;     ///< node clock of the last sample fed
  std::int64_t fifo_last_chip_us_ = 0;  ///< its chip time (chips that time-stamp)
  float fifo_period_us_ = 0.0f;         ///< the last spacing of two consecutive samples
  // Command channel state (survives start(): a reboot resets it by constructing anew).
  hal::ByteSource* downlink_ = nullptr;
  proto::DownlinkReader reader_{};
  CommandCounters cmd_{};
  bool reply_text_ = false;  ///< the command being handled came as a text line
  bool streaming_ = true;
  std::uint32_t decimate_ = 1;
  std::uint32_t decim_count_ = 0;
  std::uint32_t held_flags_ = 0;  ///< event flags of samples not sent, for the next frame
  bool tare_on_ = false;
  marg::Quat tare_ = marg::quat_identity<float>();  ///< earth-frame rotation applied to q
  bool reboot_ = false;
  CalState cal_state_ = CalState::None;
  marg::AgofSettings filter_settings_{};  ///< what start() gave the filter (a new calibration restarts it)
  CalSession session_ = CalSession::None;
  /// One calibration session at a time: its accumulator and its fit's temporaries (the
  /// normal equations, per-point residuals: here rather than on the stack of the steps that
  /// run the fit's slices) share this space; the acc and mag sessions never run together, so
  /// the union is as large as the magnetometer's. Sizes: docs/cortexm-bench.md.
  struct MagSession {
    calib::MagCalibrator cal;
    calib::MagFitWork work;
    /// A fresh magnetometer sample waits here for the next step that reads none, where it goes
    /// into the calibrator: the accumulator's work then does not fall on the steps that read
    /// the magnetometer, the longest ones (docs/cortexm-bench.md).
    calib::V3 m, a;
    bool waiting;
  };
  struct AccSession {
    calib::AccCalibrator cal;
    calib::AccFitWork work;
  };
  union CalWork {
    CalWork() : gyro() {}
    calib::GyroCalibrator gyro;
    MagSession mag;
    AccSession acc;
  } cal_work_;
  std::uint16_t pending_id_ = 0;  ///< the deferred reply's request id (`cal gyro`, a fit's `stop`)
  bool pending_text_ = false;
  std::int64_t cal_since_us_ = 0;  ///< node clock when the calibration in use was loaded or made
};

}  // namespace app
