// A node's µs clock mapped to the receiver's: offline over a whole capture (fit_clock, marg-body)
// and online over a sliding window (ClockTracker, marg-recv), both on the same lower-hull line.
//
// Each node stamps its samples with its own µs counter (32 bits on the wire, wrapping every
// 4294.97 s); the receiver notes when each frame arrived. Arrival = send + latency, and latency
// is never negative, so the node→receiver map is the lower edge of the cloud of (node time,
// arrival time) pairs: we fit host = a + b·node to the lower convex hull (the hull edge above
// a chosen node time, which minimises the summed latency above the line under the constraint
// that no pair lies below it). Latency outliers (retransmissions, buffering, a late reader)
// lie above the hull and cannot pull it. What the fit cannot see is the link's fixed minimum
// latency, common to every pair: it stays in the offset.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace marg_body {

/// Unwraps a sequence of 32-bit µs stamps (each wrap adds 2^32) to a 64-bit count whose first
/// value lies within half a wrap of near_us (the node's unwrapped time from its recording).
[[nodiscard]] std::vector<std::int64_t> unwrap_us(const std::vector<std::uint32_t>& raw, std::int64_t near_us);

struct ClockFit {
  double node0_s = 0.0;  ///< reference node time
  double host0_s = 0.0;  ///< host time at node0_s
  double rate = 1.0;     ///< host seconds per node second (1 − drift)
  std::size_t pairs = 0;
  double median_excess_ms = 0.0;  ///< median latency above the fitted floor
  double p95_excess_ms = 0.0;
  [[nodiscard]] double host_at(double node_s) const { return host0_s + rate * (node_s - node0_s); }
  [[nodiscard]] double drift_ppm() const { return (1.0 / rate - 1.0) * 1e6; }
};

/// The edge of the lower convex hull of (x[i], y[i]) (x strictly increasing, n ≥ 2) that spans
/// x_eval (the first or last edge when x_eval lies outside): its end points' indices.
void lower_hull_edge(const std::vector<double>& x, const std::vector<double>& y, double x_eval, std::size_t& a,
                     std::size_t& b);

/// Fits the lower hull of the pairs (node_s increasing), on the edge above the mean node time.
/// Fails with a message on fewer than 10 pairs, node times not increasing, or a rate more
/// than 1000 ppm from 1 (not one clock).
[[nodiscard]] bool fit_clock(const std::vector<double>& node_s, const std::vector<double>& host_s,
                             ClockFit& out, std::string& error);

struct ClockTrackerOptions {
  double window_s = 60.0;   ///< node time the live fit looks back over
  double bin_s = 0.1;       ///< of each bin of node time only the lowest pair is kept
  double chunk_s = 1.0;     ///< residual: one value per chunk of node time
  double min_span_s = 2.0;  ///< before the pairs span this, the map has the offset only (rate 1)
  double refit_s = 1.0;     ///< once fitted, the line is refitted this often (node time)
};

/// The online map of one node's clock. Per frame: add(raw stamp, arrival) → the frame's time on
/// the receiver's clock, from the pairs before and including it (causal). The window keeps one
/// pair per bin (the lowest); the line is refitted over the closed bins every refit_s:
/// O(window / bin) per refit.
///
/// Residual: for each chunk of node time, the lowest (arrival − stamped time) among its frames,
/// i.e. how far the earliest arrival lay from the map in use. With the right map it is that
/// chunk's smallest latency above the link's floor (≥ 0, small); a map off by e moves it by
/// −e. Only frames stamped by a map with a rate count. A stamp that steps
/// back, or forward by more than the arrivals plus 1 s (a restarted node, `time set`), starts
/// the map again (counted in resets()).
class ClockTracker {
 public:
  explicit ClockTracker(ClockTrackerOptions o = {}) : o_(o) {}
  /// One frame: its raw 32-bit stamp and its arrival (receiver seconds). Returns its time on
  /// the receiver's clock (s).
  double add(std::uint32_t raw_us, double arrival_s);
  /// The end of the stream: the open chunk's residual is counted too.
  void finish();
  /// The last frame's stamp unwrapped (µs; the first frame since a reset is taken as is).
  /// fit() is in absolute seconds: for reports (a double's resolution at the counter's value).
  [[nodiscard]] std::int64_t node_us() const { return ext_; }
  /// The map has a rate (the pairs spanned min_span_s); before: the offset only.
  [[nodiscard]] bool fitted() const { return fitted_; }
  [[nodiscard]] const ClockFit& fit() const { return fit_; }
  /// Largest |residual| over the closed chunks in the window (ms): the live alignment error figure.
  [[nodiscard]] double residual_ms() const;
  /// Largest |residual| over every counted chunk (ms), and their RMS.
  [[nodiscard]] double worst_ms() const { return worst_ms_; }
  [[nodiscard]] double rms_ms() const;
  [[nodiscard]] std::uint64_t chunks() const { return n_chunks_; }
  [[nodiscard]] std::uint32_t resets() const { return resets_; }
  [[nodiscard]] std::uint64_t pairs() const { return pairs_; }

 private:
  struct Pair {
    double x, y;  ///< node and arrival time relative to (x0_, y0_), s
  };
  void restart(std::uint32_t raw_us, double arrival_s);
  void set_map(Pair at, double rate);
  void refit();
  void close_chunk();

  ClockTrackerOptions o_;
  bool have_ = false;
  std::uint32_t prev_raw_ = 0;
  double prev_arrival_ = 0.0;
  std::int64_t ext_ = 0;
  std::int64_t ext0_ = 0;        ///< origin of the pairs (the first since a reset): node µs
  double y0_ = 0.0;              ///< and its arrival, s
  std::deque<Pair> bins_;        ///< lowest pair per bin, node time increasing
  std::int64_t bin_index_ = 0;
  Pair low_{0.0, 0.0};           ///< lowest (y − x) since the reset: the offset-only map
  double refit_x_ = 0.0;         ///< node time (relative) of the last refit
  bool fitted_ = false;
  Pair line_{0.0, 0.0};          ///< the map in use: through line_ with slope rate_ (relative)
  double rate_ = 1.0;
  ClockFit fit_;                 ///< the same map in absolute seconds (for reports)
  std::int64_t chunk_index_ = 0;
  bool chunk_open_ = false;
  double chunk_min_ = 0.0;
  std::deque<std::pair<double, double>> resid_;  ///< (chunk node time, residual s) in the window
  double worst_ms_ = 0.0;
  double sum_sq_ = 0.0;
  std::uint64_t n_chunks_ = 0;
  std::uint32_t resets_ = 0;
  std::uint64_t pairs_ = 0;
};

}  // namespace marg_body
