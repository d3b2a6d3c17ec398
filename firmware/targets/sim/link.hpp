// node-sim's output links beyond --out: a TCP client socket as a hal::ByteSink (the termios /
// pty / file sink is hal::lnx::SerialSink), and a wrapper that paces the writes to wall time
// (--speed) and declares the link dead after repeated failures, so a run with nobody reading
// ends instead of waiting out every write's timeout. The pacing also plays the node's clock
// error against the wall clock (--clock-ppm: the node's µs run fast or slow) and a link
// latency with seeded jitter (--latency-jitter-us), so receivers' clock alignment can be
// checked against the truth (wall_ns_at()).
#pragma once

#include <chrono>
#include <cstdint>
#include <random>
#include <string>

#include "hal/byte_sink.hpp"
#include "hal/byte_source.hpp"
#include "sim/clock.hpp"

namespace sim {

class TcpSink final : public hal::ByteSink {
 public:
  TcpSink() = default;
  ~TcpSink() override;
  TcpSink(const TcpSink&) = delete;
  TcpSink& operator=(const TcpSink&) = delete;
  /// Connects to host:port, retrying for up to connect_timeout_ms (the receiver may start
  /// after us). false with err on failure.
  bool connect(const std::string& host, const std::string& port, int connect_timeout_ms,
               int write_timeout_ms, std::string& err);
  hal::Status write(hal::ConstBytes data) override;
  /// The connected socket (the downlink reads it too), -1 before connect().
  [[nodiscard]] int fd() const { return fd_; }

 private:
  int fd_ = -1;
  int timeout_ms_ = 5000;
};

class LinkSink final : public hal::ByteSink {
 public:
  /// speed: 0 = as fast as possible, 1 = the recording's own pace, 2 = twice as fast, ...
  LinkSink(hal::ByteSink& inner, VirtualClock& clock, double speed, std::uint32_t max_failures = 3)
      : inner_(inner), clock_(clock), speed_(speed), max_failures_(max_failures) {}
  hal::Status write(hal::ConstBytes data) override;
  /// Waits until wall time has caught up with the virtual clock (speed > 0). write() does
  /// it; the downlink's reads do it too, so a node that sends nothing (stream off) still
  /// runs at the recording's pace.
  void pace();
  /// The node's clock runs ppm fast (negative: slow) against the wall clock: a virtual µs
  /// lasts 1 / (speed · (1 + ppm·1e-6)) wall µs. Needs speed > 0.
  void set_clock_ppm(double ppm) { ppm_ = ppm; }
  /// Every write is held back by a latency drawn from an exponential distribution of this
  /// mean (µs), seeded; a write never overtakes the one before it (a FIFO link). Needs speed > 0.
  void set_latency_jitter(double mean_us, std::uint64_t seed) {
    jitter_mean_us_ = mean_us;
    rng_.seed(seed);
  }
  /// Anchors the pacing: the virtual instant v_us happens at the wall instant wall_ns
  /// (steady_clock ns since its epoch) instead of at the first write; writes before it wait.
  void anchor(std::int64_t v_us, std::int64_t wall_ns) {
    started_ = true;
    v0_us_ = v_us;
    w0_ = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(wall_ns));
  }
  /// The wall time (steady_clock, ns since its epoch) at which the virtual instant v_us
  /// happens: the truth a receiver's clock alignment should find. Valid once pacing started.
  [[nodiscard]] std::int64_t wall_ns_at(std::int64_t v_us) const;
  /// The wall time (steady_clock ns) at which the last write went out.
  [[nodiscard]] std::int64_t last_sent_ns() const { return last_sent_ns_; }
  /// The latency drawn for the last write (µs; 0 without jitter). What it actually waited can
  /// be more: the FIFO order and the host's sleep overshoot only add.
  [[nodiscard]] double last_drawn_us() const { return last_drawn_us_; }
  [[nodiscard]] bool started() const { return started_; }
  [[nodiscard]] bool dead() const { return dead_; }
  [[nodiscard]] std::uint64_t bytes() const { return bytes_; }
  [[nodiscard]] std::uint32_t failures() const { return failures_total_; }
  [[nodiscard]] hal::Status last_error() const { return last_error_; }

 private:
  hal::ByteSink& inner_;
  VirtualClock& clock_;
  double speed_;
  std::uint32_t max_failures_;
  double ppm_ = 0.0;
  double jitter_mean_us_ = 0.0;
  std::mt19937_64 rng_{1};
  std::chrono::steady_clock::time_point send_due_{};  ///< the last write's departure (FIFO)
  std::int64_t last_sent_ns_ = 0;
  double last_drawn_us_ = 0.0;
  bool started_ = false;
  std::int64_t v0_us_ = 0;
  std::chrono::steady_clock::time_point w0_{};
  std::uint32_t failures_in_row_ = 0;
  std::uint32_t failures_total_ = 0;
  bool dead_ = false;
  std::uint64_t bytes_ = 0;
  hal::Status last_error_ = hal::Status::Ok;
};

/// A downlink read through the link's pacing (see LinkSink::pace).
class PacedSource final : public hal::ByteSource {
 public:
  PacedSource(hal::ByteSource& inner, LinkSink& link) : inner_(inner), link_(link) {}
  hal::Status read(hal::Bytes out, std::size_t& n) override {
    link_.pace();
    return inner_.read(out, n);
  }

 private:
  hal::ByteSource& inner_;
  LinkSink& link_;
};

/// Splits "HOST:PORT" (HOST may be [v6]); false when malformed.
[[nodiscard]] bool split_host_port(const std::string& s, std::string& host, std::string& port);

}  // namespace sim
