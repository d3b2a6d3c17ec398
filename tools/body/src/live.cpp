// Joint angles while the streams come in (live.hpp).
#include "marg_body/live.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "marg_body/align.hpp"

namespace marg_body {
namespace {
marg::QuatT<double> nan_quat() { return marg::QuatT<double>::Constant(std::numeric_limits<double>::quiet_NaN()); }
}  // namespace

struct LiveBody::Node {
  NodeFilter filter;
  NodeSeries series;  ///< everything until the calibration, then what the next rows need
  NodeSeries pose;    ///< the samples in the pending pose window
  double last_node_s = -std::numeric_limits<double>::infinity();
  double last_t_host = -std::numeric_limits<double>::infinity();
};

LiveBody::LiveBody() = default;
LiveBody::~LiveBody() = default;

bool LiveBody::init(const BodyConfig& cfg, const PipelineOptions& o, double wait_s, std::string& error) {
  if (!(o.rate_hz > 0.0) || !(o.max_gap_s > 0.0) || !(wait_s >= 0.0)) {
    error = "rate and gap limit must be > 0, the wait >= 0";
    return false;
  }
  cfg_ = cfg;
  o_ = o;
  wait_s_ = wait_s;
  pose_pending_ = true;
  pose_start_s_ = cfg.calibration_start_s;
  flex_.assign(cfg.joints.size(), FlexionProgress{});
  nodes_.clear();
  reports_.assign(cfg.segments.size(), NodeReport{});
  for (std::size_t s = 0; s < cfg.segments.size(); ++s) {
    nodes_.push_back(std::make_unique<Node>());
    if (!nodes_.back()->filter.init(o, error)) return false;
    reports_[s].node = cfg.segments[s].node;
    reports_[s].segment = cfg.segments[s].name;
  }
  return true;
}

void LiveBody::add(int node, double node_s, double t_host, const marg_host::RecordingRow& row) {
  const int seg = cfg_.segment_of_node(node);
  if (seg < 0) {
    ++unknown_;
    return;
  }
  Node& n = *nodes_[static_cast<std::size_t>(seg)];
  NodeReport& rep = reports_[static_cast<std::size_t>(seg)];
  if (!(node_s > n.last_node_s)) {
    ++stale_;
    return;
  }
  if (!(t_host > n.last_t_host)) {
    // The live map was refitted and put this sample before the one before: the filter still
    // takes it (its time step is node time), the grid gets it 1 µs after the one before.
    ++stepped_back_;
    t_host = n.last_t_host + 1e-6;
  }
  if (t_host < emitted_until_) ++late_;  // the rows up to there went out without it
  n.last_node_s = node_s;
  n.last_t_host = t_host;
  rep.present = true;
  ++rep.samples;
  const std::size_t had_q = n.series.q.size();
  n.filter.feed(node_s, t_host, row, n.series, rep);
  // The pose window's samples aside (the series is trimmed as rows go out), and until the
  // functional step has run, those of the flexion windows with max_gap_s more on either side
  // (the child's gyro is interpolated at the parent's instants: the same neighbours as offline).
  const bool in_pose = pose_pending_ && t_host >= pose_start_s_ && t_host <= pose_end_s();
  bool in_flexion = false;
  if (!functional_done_)
    for (const JointConfig& j : cfg_.joints)
      in_flexion = in_flexion || (j.functional() && t_host >= j.flexion_start_s - o_.max_gap_s &&
                                  t_host <= j.flexion_end_s + o_.max_gap_s);
  if (in_pose || in_flexion) {
    n.pose.raw_t_host.push_back(t_host);
    n.pose.gyr.push_back(n.series.gyr.back());
    n.pose.acc.push_back(n.series.acc.back());
    if (in_pose && n.series.q.size() > had_q) {
      n.pose.t_host.push_back(t_host);
      n.pose.q.push_back(n.series.q.back());
    }
  }
  if (functional_pending()) track_flexion(static_cast<std::size_t>(seg), t_host);
  if (!have_k_) {
    next_k_ = static_cast<long>(std::ceil(t_host * o_.rate_hz - 1e-9));
    have_k_ = true;
  }
}

bool LiveBody::request_pose(double now, double start_s, std::string& error) {
  char b[160];
  if (!std::isfinite(start_s) || start_s < now) {
    std::snprintf(b, sizeof b, "a pose window must start at or after now (%.3f s), not at %.3f s", now, start_s);
    error = b;
    return false;
  }
  if (pose_pending_ && now >= pose_start_s_) {
    std::snprintf(b, sizeof b, "the pose window %.2f … %.2f s has started and is not decided yet", pose_start_s_,
                  pose_end_s());
    error = b;
    return false;
  }
  pose_pending_ = true;
  pose_start_s_ = start_s;
  for (const auto& n : nodes_) n->pose = NodeSeries{};
  return true;
}

void LiveBody::track_flexion(std::size_t seg, double t_host) {
  const double hi = o_.functional_opts.min_flexion_deg * 2.0 / 3.0, lo = hi / 2.0;
  for (std::size_t k = 0; k < cfg_.joints.size(); ++k) {
    const JointConfig& j = cfg_.joints[k];
    if (!j.functional() || (j.parent != seg && j.child != seg)) continue;
    if (t_host < j.flexion_start_s || t_host > j.flexion_end_s) continue;
    const NodeSeries& p = nodes_[j.parent]->series;
    const NodeSeries& c = nodes_[j.child]->series;
    if (p.q.empty() || c.q.empty()) continue;
    const marg::QuatT<double> rel = marg::quat_mul(marg::quat_conj(p.q.back()), c.q.back());
    FlexionProgress& f = flex_[k];
    if (!f.started) {
      f.rel0 = rel;
      f.started = true;
    }
    const double a = marg::quat_angle(f.rel0, rel) * 180.0 / 3.14159265358979323846;
    f.seen_deg = std::max(f.seen_deg, a);
    if (!f.bent && a > hi) {
      f.bent = true;
    } else if (f.bent && a < lo) {
      f.bent = false;
      ++f.flexions;
    }
  }
}

double LiveBody::calibration_due_s() const {
  double due = pose_end_s();
  if (!functional_done_ && o_.functional)
    for (const JointConfig& j : cfg_.joints)
      if (j.functional()) due = std::max(due, j.flexion_end_s);
  return due;
}

bool LiveBody::calibrate(std::string& error) {
  pose_pending_ = false;
  std::vector<NodeReport> reps = reports_;
  BodyConfig window = cfg_;
  window.calibration_start_s = pose_start_s_;
  std::vector<NodeSeries> pose;
  for (const auto& n : nodes_) pose.push_back(std::move(n->pose));
  for (const auto& n : nodes_) n->pose = NodeSeries{};
  PoseCalibration cal;
  bool ok = calibrate_pose(window, pose, o_, reps, cal, error);
  // The functional step: its axes found once (the flexion windows are the config's), then
  // applied to this pose and every later one. Refused, it refuses this attempt; later poses
  // keep their own mountings for its joints (reported not applied, with the reason).
  if (ok && !functional_done_) {
    functional_done_ = true;
    if (!estimate_functional_axes(window, pose, o_, reps, cal, error)) {
      ok = false;
      functional_ = cal.functional;
      for (const JointConfig& j : cfg_.joints)
        if (j.functional() && std::none_of(functional_.begin(), functional_.end(),
                                           [&](const FunctionalReport& f) { return f.joint == j.name; })) {
          FunctionalReport f;
          f.joint = j.name;
          f.reason = "refused: " + error;
          functional_.push_back(f);
        }
    } else {
      functional_ = cal.functional;
    }
  }
  if (ok) {
    cal.functional = functional_;
    ok = apply_functional_axes(window, pose, reps, cal, error);
  }
  if (!ok) {
    refused_ = true;
    ++refusals_;
    return false;
  }
  cal_ = cal;
  reports_ = reps;
  refused_ = false;
  ++accepted_;
  if (calibrated_) return true;  // a re-calibration: the rows go on from where they are
  calibrated_ = true;
  // The rows start where the earliest node's orientations start (the offline grid's start).
  double t_lo = std::numeric_limits<double>::infinity();
  for (const auto& n : nodes_)
    if (!n->series.t_host.empty()) t_lo = std::min(t_lo, n->series.t_host.front());
  if (std::isfinite(t_lo)) next_k_ = static_cast<long>(std::ceil(t_lo * o_.rate_hz - 1e-9));
  return true;
}

void LiveBody::emit_until(double t_end, std::vector<LiveRow>& out) {
  std::vector<double> grid;
  for (long k = next_k_; static_cast<double>(k) / o_.rate_hz <= t_end + 1e-9; ++k)
    grid.push_back(static_cast<double>(k) / o_.rate_hz);
  if (grid.empty()) return;
  std::vector<std::vector<marg::QuatT<double>>> seg_q(nodes_.size());
  for (std::size_t s = 0; s < nodes_.size(); ++s)
    seg_q[s] = resample_slerp(nodes_[s]->series.t_host, nodes_[s]->series.q, grid, o_.max_gap_s, nullptr);
  std::vector<marg::QuatT<double>> row_q(nodes_.size());
  for (std::size_t g = 0; g < grid.size(); ++g) {
    for (std::size_t s = 0; s < nodes_.size(); ++s) row_q[s] = seg_q[s][g];
    LiveRow r;
    r.t_s = grid[g];
    joint_row(cfg_, cal_, row_q, r.angles_deg);
    r.segment_q.resize(nodes_.size());
    for (std::size_t s = 0; s < nodes_.size(); ++s)
      r.segment_q[s] = row_q[s].allFinite() && cal_.mount[s].allFinite() ? marg::quat_mul(row_q[s], cal_.mount[s])
                                                                          : nan_quat();
    out.push_back(std::move(r));
    ++rows_;
  }
  next_k_ += static_cast<long>(grid.size());
  emitted_until_ = grid.back();
  // Keep per node only the last orientation before the next row (its left neighbour).
  const double next_t = static_cast<double>(next_k_) / o_.rate_hz;
  for (const auto& n : nodes_) {
    NodeSeries& d = n->series;
    std::size_t keep = 0;
    while (keep + 1 < d.t_host.size() && d.t_host[keep + 1] <= next_t) ++keep;
    d.t_host.erase(d.t_host.begin(), d.t_host.begin() + static_cast<long>(keep));
    d.q.erase(d.q.begin(), d.q.begin() + static_cast<long>(keep));
    d.raw_t_host.clear();
    d.gyr.clear();
    d.acc.clear();
  }
}

bool LiveBody::poll(double now, std::vector<LiveRow>& out, std::string& error) {
  // Every node with data has reached t_all; a node further behind than wait_s is not waited for.
  double t_all = std::numeric_limits<double>::infinity(), t_any = -t_all;
  for (const auto& n : nodes_) {
    if (!std::isfinite(n->last_t_host)) continue;
    t_any = std::max(t_any, n->last_t_host);
    if (n->last_t_host >= now - wait_s_) t_all = std::min(t_all, n->last_t_host);
  }
  if (!std::isfinite(t_any)) return true;
  const double ready = std::min(t_all, t_any);
  bool ok = true;
  if (pose_pending_ && ready >= calibration_due_s()) ok = calibrate(error);
  if (calibrated_) {
    emit_until(ready, out);
  } else if (!pose_pending_) {
    // Refused with no calibration to go on with: nothing can go out, nothing is held.
    for (const auto& n : nodes_) n->series = NodeSeries{};
  }
  return ok;
}

bool LiveBody::finish(std::vector<LiveRow>& out, std::string& error) {
  double t_any = -std::numeric_limits<double>::infinity();
  for (const auto& n : nodes_) t_any = std::max(t_any, n->last_t_host);
  if (!std::isfinite(t_any)) return true;
  if (!calibrated_) {
    if (!pose_pending_) return true;  // refused, and no window since: nothing is held
    if (!calibrate(error)) return false;
  }
  emit_until(t_any, out);
  return true;
}

}  // namespace marg_body
