// The simulated node: virtual clock and bus, the chip models of one chip set, the real
// drivers on top, the firmware application, and a run over a recording (what node-sim does
// and what the firmware-in-simulation tests check).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "app/node.hpp"
#include "hal/byte_source.hpp"
#include "proto/command.hpp"
#include "marg_host/recording.hpp"
#include "proto/decoder.hpp"
#include "sim/bus.hpp"
#include "sim/chip_errors.hpp"
#include "sim/chip_model.hpp"
#include "sim/clock.hpp"
#include "sim/fault.hpp"
#include "sim/host_io.hpp"
#include "sim/irq.hpp"
#include "sim/register_model.hpp"

namespace sim {

/// Known chip sets: "lsm6dsox+lis3mdl" (default), "icm20948".
[[nodiscard]] bool valid_chip_set(const std::string& chips);

class Rig {
 public:
  explicit Rig(const std::string& chips);
  ~Rig();
  Rig(const Rig&) = delete;
  Rig& operator=(const Rig&) = delete;

  VirtualClock clock;
  VirtualBus bus;
  /// The node's µs counter at the recording start (node-sim --clock-offset-us): its frames'
  /// stamps are offset + µs since then, modulo 2^32 on the wire.
  std::int64_t time_offset_us = 0;
  /// Called once the recording's start on the virtual clock (t0) is known, before its first
  /// row (node-sim --start-at anchors its wall-clock pacing there).
  std::function<void(std::int64_t t0_us)> on_recording_start;
  MemStorage storage;
  std::unique_ptr<drivers::ImuDriver> imu;
  std::unique_ptr<drivers::MagDriver> mag;
  std::unique_ptr<SimDataReady> drdy;
  ImuModel* imu_model = nullptr;
  MagModel* mag_model = nullptr;

  /// Puts errors (hard/soft iron, offsets, scales, mounting) between the motion and the chip
  /// models: imu_model / mag_model then point at the wrappers. May be called again.
  void set_chip_errors(const ChipErrors& e);
  [[nodiscard]] const ChipErrors& chip_errors() const { return errors_; }

  /// The model for a fault spec's device name, or nullptr.
  [[nodiscard]] RegisterModel* model(const std::string& device);
  [[nodiscard]] const std::string& chips() const { return chips_; }

 private:
  std::string chips_;
  ChipErrors errors_;
  ImuModel* raw_imu_ = nullptr;
  MagModel* raw_mag_ = nullptr;
  std::unique_ptr<ErroredImu> errored_imu_;
  std::unique_ptr<ErroredMag> errored_mag_;
  std::vector<std::unique_ptr<RegisterModel>> models_;
  std::vector<std::string> names_;
};

struct OutRow {
  std::uint32_t seq = 0;
  std::int64_t t_us = 0;  ///< relative to the recording start
  double q[4] = {1, 0, 0, 0};
  std::uint32_t flags = 0;
};

/// The node's binary output decoded back into rows (the text form goes through LineSink);
/// command replies in it go to the reply callback.
class FrameSink final : public hal::ByteSink {
 public:
  using Callback = std::function<void(const OutRow& row, const proto::Frame& frame)>;
  using ReplyCallback = std::function<void(const proto::Reply& reply)>;
  explicit FrameSink(Callback cb, ReplyCallback rcb = {}) : cb_(std::move(cb)), rcb_(std::move(rcb)) {}
  hal::Status write(hal::ConstBytes data) override;
  [[nodiscard]] const proto::DecoderCounters& counters() const { return dec_.counters(); }

 private:
  Callback cb_;
  ReplyCallback rcb_;
  proto::Decoder dec_;
  bool have_t_ = false;
  std::uint32_t last_t_ = 0;
  std::int64_t t_ext_ = 0;  ///< the wire's 32-bit time stamp, unwrapped
};

/// Both sinks get every write; the result is the second one's (the real link's).
class TeeSink final : public hal::ByteSink {
 public:
  TeeSink(hal::ByteSink& a, hal::ByteSink& b) : a_(a), b_(b) {}
  hal::Status write(hal::ConstBytes data) override {
    (void)a_.write(data);
    return b_.write(data);
  }

 private:
  hal::ByteSink& a_;
  hal::ByteSink& b_;
};

/// One line of a --commands script: "<seconds> <command>", seconds into the recording.
struct ScriptCommand {
  std::int64_t t_us = 0;  ///< relative to the recording start
  std::string text;
  int line = 0;           ///< its line in the file: also the request id
};
/// Reads a script; '#' starts a comment, blank lines are skipped. false with err =
/// "FILE:LINE: why" on a malformed line (time not a number, negative, out of order, no
/// command, command longer than the protocol allows). The commands themselves are not
/// checked here: the node answers a bad one with a nack.
[[nodiscard]] bool load_command_script(const std::string& path, std::vector<ScriptCommand>& out,
                                       std::string& err);

/// The script as a downlink: each command becomes available once the virtual clock passes
/// its time (a command frame, or a text line when `text`), with its line as request id.
class ScriptSource final : public hal::ByteSource {
 public:
  ScriptSource(VirtualClock& clock, std::vector<ScriptCommand> cmds, bool text)
      : clock_(clock), cmds_(std::move(cmds)), text_(text) {}
  void set_origin(std::int64_t t0_us) { t0_ = t0_us; }
  hal::Status read(hal::Bytes out, std::size_t& n) override;
  [[nodiscard]] bool done() const { return next_ == cmds_.size() && pos_ == bytes_.size(); }

 private:
  VirtualClock& clock_;
  std::vector<ScriptCommand> cmds_;
  bool text_;
  std::int64_t t0_ = 0;
  std::size_t next_ = 0;
  std::vector<std::uint8_t> bytes_;
  std::size_t pos_ = 0;
};

/// Reads the first source, then the second (a script beside a live link).
class ChainSource final : public hal::ByteSource {
 public:
  ChainSource(hal::ByteSource* a, hal::ByteSource* b) : a_(a), b_(b) {}
  hal::Status read(hal::Bytes out, std::size_t& n) override;

 private:
  hal::ByteSource* a_;
  hal::ByteSource* b_;
};

/// A command reply the node sent, decoded back, with the time it went out.
struct ReplyRow {
  std::int64_t t_us = 0;  ///< relative to the recording start
  proto::Reply reply;
};

struct RunResult {
  std::vector<OutRow> rows;   ///< every frame or line the node sent, decoded back
  app::NodeCounters counters;
  app::StartupReport startup;
  std::uint32_t bus_errors = 0;
  std::uint32_t fault_hits = 0;
  std::int64_t t0_us = 0;
  std::size_t rows_played = 0;
  std::uint32_t parse_errors = 0;  ///< lines that did not parse, or bad frames (CRC, COBS, length)
  proto::DecoderCounters frames{};  ///< binary output: the decoder's counters
  std::vector<ReplyRow> replies;    ///< every command reply, in order
  app::CommandCounters commands{};  ///< the node's command channel counters (last boot)
  std::uint32_t reboots = 0;        ///< `reboot` commands served (the node started again)
  std::uint32_t stalls = 0;         ///< node:stall windows served (the node not run meanwhile)
};

/// Earliest recording start on the virtual clock; start-up runs before it.
constexpr std::int64_t kReplayOriginUs = 2000000;

/// Runs the firmware over the recording on this rig. false (with err) when a fault names an
/// unknown device or the node does not start (no accelerometer/gyro). The node's time stamps
/// are relative to the recording start (Node::set_time_origin). Its output is decoded back
/// into out.rows (binary or text, as config.output says) and, when link is given, also
/// written there (node-sim's serial/TCP output); the node sees link's write status.
/// downlink: the node's command input (a script's times are set relative to the recording
/// start when script is given; it may also be part of downlink, e.g. in a ChainSource). A
/// `reboot` builds the node anew on the same rig (storage kept) and starts it again.
[[nodiscard]] bool run_recording(Rig& rig, const marg_host::Recording& rec,
                                 const std::vector<FaultSpec>& faults, const app::NodeConfig& config,
                                 RunResult& out, std::string& err, hal::ByteSink* link = nullptr,
                                 hal::ByteSource* downlink = nullptr, ScriptSource* script = nullptr);

/// Parses one output line; false when malformed.
[[nodiscard]] bool parse_line(const std::string& line, OutRow& row);

}  // namespace sim
