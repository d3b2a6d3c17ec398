// Clock maps, offline and online (clock.hpp).
#include "marg_body/clock.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace marg_body {

std::vector<std::int64_t> unwrap_us(const std::vector<std::uint32_t>& raw, std::int64_t near_us) {
  std::vector<std::int64_t> out;
  out.reserve(raw.size());
  if (raw.empty()) return out;
  constexpr std::int64_t kWrap = std::int64_t(1) << 32;
  // The wrap count of the first stamp: the one that puts it nearest the recording's time.
  const std::int64_t k = static_cast<std::int64_t>(std::llround(static_cast<double>(near_us - static_cast<std::int64_t>(raw[0])) / static_cast<double>(kWrap)));
  std::int64_t base = k * kWrap;
  std::uint32_t prev = raw[0];
  for (std::uint32_t r : raw) {
    if (r < prev && prev - r > 0x80000000u) base += kWrap;  // wrapped forward
    out.push_back(base + static_cast<std::int64_t>(r));
    prev = r;
  }
  return out;
}

void lower_hull_edge(const std::vector<double>& x, const std::vector<double>& y, double x_eval, std::size_t& a,
                     std::size_t& b) {
  const std::size_t n = x.size();
  // Relative to the first point: small numbers, a well-conditioned cross product.
  const double x0 = x[0], y0 = y[0];
  std::vector<std::size_t> hull;  // lower hull by Andrew's monotone chain
  hull.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double xi = x[i] - x0, yi = y[i] - y0;
    while (hull.size() >= 2) {
      const std::size_t p = hull[hull.size() - 2], q = hull.back();
      const double xp = x[p] - x0, yp = y[p] - y0, xq = x[q] - x0, yq = y[q] - y0;
      const double cross = (xq - xp) * (yi - yp) - (yq - yp) * (xi - xp);
      if (cross <= 0.0) hull.pop_back();  // q lies on or above the chord p→i
      else break;
    }
    hull.push_back(i);
  }
  std::size_t e = 0;
  while (e + 2 < hull.size() && x[hull[e + 1]] - x0 < x_eval - x0) ++e;
  a = hull[e];
  b = hull[std::min(e + 1, hull.size() - 1)];
}

bool fit_clock(const std::vector<double>& node_s, const std::vector<double>& host_s, ClockFit& out,
               std::string& error) {
  out = ClockFit{};
  const std::size_t n = node_s.size();
  if (n != host_s.size() || n < 10) {
    error = "clock fit needs at least 10 (node, host) time pairs, got " + std::to_string(std::min(n, host_s.size()));
    return false;
  }
  for (std::size_t i = 1; i < n; ++i)
    if (!(node_s[i] > node_s[i - 1])) {
      error = "node time stamps do not increase at pair " + std::to_string(i + 1);
      return false;
    }
  double xm = 0.0;
  for (double x : node_s) xm += x - node_s[0];
  xm = node_s[0] + xm / static_cast<double>(n);
  std::size_t a = 0, b = 0;
  lower_hull_edge(node_s, host_s, xm, a, b);
  if (a == b) {
    error = "clock fit: degenerate pairs";
    return false;
  }
  const double rate = (host_s[b] - host_s[a]) / (node_s[b] - node_s[a]);
  if (!(std::fabs(rate - 1.0) < 1e-3)) {
    error = "clock fit: node clock runs " + std::to_string((1.0 / rate - 1.0) * 1e6) +
            " ppm off the host's (more than 1000: not one clock, or the wrong sync file)";
    return false;
  }
  out.node0_s = node_s[a];
  out.host0_s = host_s[a];
  out.rate = rate;
  out.pairs = n;
  std::vector<double> excess(n);
  for (std::size_t i = 0; i < n; ++i) excess[i] = (host_s[i] - out.host_at(node_s[i])) * 1e3;
  std::sort(excess.begin(), excess.end());
  out.median_excess_ms = excess[n / 2];
  out.p95_excess_ms = excess[std::min(n - 1, (n * 95) / 100)];
  return true;
}

void ClockTracker::restart(std::uint32_t raw_us, double arrival_s) {
  ext_ = raw_us;
  ext0_ = ext_;
  y0_ = arrival_s;
  bins_.clear();
  low_ = Pair{0.0, 0.0};
  fitted_ = false;
  fit_ = ClockFit{};
  set_map(low_, 1.0);
  chunk_open_ = false;
  resid_.clear();
  refit_x_ = 0.0;
}

double ClockTracker::add(std::uint32_t raw_us, double arrival_s) {
  if (!have_) {
    restart(raw_us, arrival_s);
    have_ = true;
  } else {
    const std::int32_t d = static_cast<std::int32_t>(raw_us - prev_raw_);
    if (d < 0 || static_cast<double>(d) * 1e-6 > arrival_s - prev_arrival_ + 1.0) {
      if (chunk_open_) close_chunk();
      restart(raw_us, arrival_s);
      ++resets_;
    } else {
      ext_ += d;
    }
  }
  prev_raw_ = raw_us;
  prev_arrival_ = arrival_s;
  ++pairs_;
  // Relative to the first pair, from the integer count: exact whatever the counter's value.
  const Pair p{static_cast<double>(ext_ - ext0_) * 1e-6, arrival_s - y0_};

  // The offset-only map: the lowest pair so far.
  if (p.y - p.x < low_.y - low_.x) low_ = p;

  // One pair per bin, the lowest; a bin that closes refits the line.
  const auto bin = static_cast<std::int64_t>(std::floor(p.x / o_.bin_s));
  if (bins_.empty() || bin > bin_index_) {
    const bool closed = !bins_.empty();
    bins_.push_back(p);
    bin_index_ = bin;
    while (!bins_.empty() && bins_.front().x < p.x - o_.window_s) bins_.pop_front();
    if (closed && (!fitted_ || p.x - refit_x_ >= o_.refit_s)) {
      refit_x_ = p.x;
      refit();
    }
  } else if (p.y - p.x < bins_.back().y - bins_.back().x) {
    bins_.back() = p;
  }
  if (!fitted_) set_map(low_, 1.0);
  const double t = y0_ + (line_.y + rate_ * (p.x - line_.x));

  // The residual of this chunk: the earliest arrival against the map in use.
  const auto chunk = static_cast<std::int64_t>(std::floor(p.x / o_.chunk_s));
  if (chunk_open_ && chunk != chunk_index_) close_chunk();
  if (!chunk_open_) {
    chunk_open_ = true;
    chunk_index_ = chunk;
    chunk_min_ = std::numeric_limits<double>::infinity();
  }
  // Only frames stamped by a map with a rate count.
  if (fitted_) chunk_min_ = std::min(chunk_min_, arrival_s - t);
  return t;
}

void ClockTracker::refit() {
  // Only closed bins: the open one holds the lowest of a few pairs so far.
  const std::size_t n = bins_.size() - 1;
  if (n < 3 || bins_[n - 1].x - bins_.front().x < o_.min_span_s) return;
  std::vector<double> x(n), y(n);
  double xm = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = bins_[i].x;
    y[i] = bins_[i].y;
    xm += x[i];
  }
  xm /= static_cast<double>(n);
  std::size_t a = 0, b = 0;
  lower_hull_edge(x, y, xm, a, b);
  if (a == b) return;
  const double rate = (y[b] - y[a]) / (x[b] - x[a]);
  if (!(std::fabs(rate - 1.0) < 1e-3)) return;  // not one clock (yet): keep the map in use
  fitted_ = true;
  set_map(Pair{x[a], y[a]}, rate);
}

void ClockTracker::set_map(Pair at, double rate) {
  line_ = at;
  rate_ = rate;
  fit_.node0_s = static_cast<double>(ext0_) * 1e-6 + at.x;
  fit_.host0_s = y0_ + at.y;
  fit_.rate = rate;
  fit_.pairs = static_cast<std::size_t>(pairs_);
}

void ClockTracker::finish() {
  if (chunk_open_) close_chunk();
}

void ClockTracker::close_chunk() {
  chunk_open_ = false;
  if (!std::isfinite(chunk_min_)) return;  // no frame of it was stamped by a fitted map
  const double x = static_cast<double>(chunk_index_) * o_.chunk_s;
  resid_.emplace_back(x, chunk_min_);
  while (!resid_.empty() && resid_.front().first < x - o_.window_s) resid_.pop_front();
  worst_ms_ = std::max(worst_ms_, std::fabs(chunk_min_) * 1e3);
  sum_sq_ += chunk_min_ * chunk_min_;
  ++n_chunks_;
}

double ClockTracker::residual_ms() const {
  double r = 0.0;
  for (const auto& c : resid_) r = std::max(r, std::fabs(c.second));
  return r * 1e3;
}

double ClockTracker::rms_ms() const {
  return n_chunks_ > 0 ? std::sqrt(sum_sq_ / static_cast<double>(n_chunks_)) * 1e3 : 0.0;
}

}  // namespace marg_body
