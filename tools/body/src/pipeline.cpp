// The offline body pipeline (pipeline.hpp).
#include "marg_body/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

#include "marg_body/sto.hpp"
#include "marg_eval/filters.hpp"
#include "marg_host/recording.hpp"

namespace marg_body {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
using Clock = std::chrono::steady_clock;

bool fail(std::string& error, const std::string& msg) {
  error = msg;
  return false;
}

std::string base_name(const std::string& p) {
  const std::size_t s = p.find_last_of('/');
  return s == std::string::npos ? p : p.substr(s + 1);
}

std::string sync_path(const std::string& p) {
  for (const char* ext : {".csv.gz", ".csv"}) {
    const std::string e(ext);
    if (p.size() > e.size() && p.compare(p.size() - e.size(), e.size(), e) == 0)
      return p.substr(0, p.size() - e.size()) + ".sync.csv";
  }
  return p + ".sync.csv";
}

bool read_sync(const std::string& path, std::vector<std::uint32_t>& raw, std::vector<double>& host,
               std::string& error) {
  std::ifstream f(path);
  if (!f) return fail(error, path + ": cannot open (the node's sync file: node_us,host_s pairs; or use --clock trust)");
  std::string line;
  std::size_t n = 0;
  while (std::getline(f, line)) {
    ++n;
    if (n == 1 && line.rfind("node_us", 0) == 0) continue;
    if (line.empty()) continue;
    unsigned long long us = 0;
    double h = 0.0;
    char tail = 0;
    if (std::sscanf(line.c_str(), "%llu,%lf%c", &us, &h, &tail) != 2 || us > 0xffffffffull || !std::isfinite(h))
      return fail(error, path + ":" + std::to_string(n) + ": expected node_us,host_s (a 32-bit count and seconds)");
    raw.push_back(static_cast<std::uint32_t>(us));
    host.push_back(h);
  }
  return true;
}

marg::QuatT<double> mean_quat(const std::vector<marg::QuatT<double>>& qs) {
  marg::QuatT<double> s = marg::QuatT<double>::Zero();
  for (const auto& q : qs) s += (q.dot(qs.front()) < 0.0 ? -q : q);
  return s.normalized();
}

double quat_angle_deg(const marg::QuatT<double>& a, const marg::QuatT<double>& b) {
  return 2.0 * std::acos(std::min(1.0, std::fabs(a.dot(b)))) / kDeg;
}

/// Segment axes → earth for a subject facing along heading psi (rad from north towards west).
marg::QuatT<double> pose_frame(double psi) {
  Mat3d b;
  b.col(0) = Vec3d::UnitX();
  b.col(1) = Vec3d::UnitZ();
  b.col(2) = -Vec3d::UnitY();
  return marg::quat_from_matrix(Mat3d(axis_rotation(2, psi) * b));
}


}  // namespace

struct NodeFilter::Impl {
  std::unique_ptr<marg_eval::FilterRun> run;
  marg_host::SampleConverter conv;
  double prev_t = std::nan("");
  double max_gap_s = 0.1;
};

NodeFilter::NodeFilter() = default;
NodeFilter::~NodeFilter() = default;
NodeFilter::NodeFilter(NodeFilter&&) noexcept = default;
NodeFilter& NodeFilter::operator=(NodeFilter&&) noexcept = default;

bool NodeFilter::init(const PipelineOptions& o, std::string& error) {
  std::vector<std::unique_ptr<marg_eval::FilterConfig>> filters;
  if (!marg_eval::parse_filter_list("agof", filters, error)) return false;
  for (const std::string& set : o.filter_sets)
    if (!marg_eval::apply_set(set, filters, error)) return false;
  impl_ = std::make_unique<Impl>();
  impl_->run = filters.front()->make();
  impl_->max_gap_s = o.max_gap_s;
  return true;
}

void NodeFilter::feed(double node_s, double t_host, const marg_host::RecordingRow& row, NodeSeries& d,
                      NodeReport& rep) {
  Impl& m = *impl_;
  // After a dropout the filter's state is stale: start it again from the next sample
  // (the core initialises from the accelerometer and magnetometer).
  if (node_s - m.prev_t > m.max_gap_s) {
    m.run->reset();
    ++rep.restarts;
  }
  m.prev_t = node_s;
  const marg::UpdateStatus st = m.run->update(m.conv.convert(row));
  (void)st;  // every status is counted by the core; what matters here is whether it has an orientation
  d.raw_t_host.push_back(t_host);
  d.gyr.push_back(row.gyr);
  d.acc.push_back(row.acc);
  if (m.run->initialised()) {
    d.t_host.push_back(t_host);
    d.q.push_back(m.run->orientation().cast<double>());
  } else {
    ++rep.before_init;
  }
}

int node_id_from_path(const std::string& path) {
  const std::string b = base_name(path);
  if (b.rfind("node", 0) != 0) return -1;
  std::size_t i = 4;
  int id = 0;
  while (i < b.size() && std::isdigit(static_cast<unsigned char>(b[i])) && id <= 255) id = id * 10 + (b[i++] - '0');
  if (i == 4 || id > 255) return -1;
  const std::string rest = b.substr(i);
  return rest == ".csv" || rest == ".csv.gz" ? id : -1;
}

bool prepare_capture(const BodyConfig& cfg, const std::vector<std::string>& files, const PipelineOptions& o,
                     PreparedCapture& out, std::string& error) {
  out = PreparedCapture{};
  if (!(o.rate_hz > 0.0) || !(o.max_gap_s > 0.0)) return fail(error, "rate and gap limit must be > 0");
  out.nodes.resize(cfg.segments.size());
  std::vector<std::string> file_of(cfg.segments.size());
  for (const std::string& f : files) {
    const int id = node_id_from_path(f);
    if (id < 0) return fail(error, f + ": cannot tell the node id (name the file node<ID>.csv or node<ID>.csv.gz)");
    const int seg = cfg.segment_of_node(id);
    if (seg < 0) {
      std::string known;
      for (const SegmentConfig& s : cfg.segments) known += (known.empty() ? "" : ", ") + std::to_string(s.node);
      return fail(error, f + ": node " + std::to_string(id) + " is not in the body config (its nodes: " + known + ")");
    }
    if (!file_of[static_cast<std::size_t>(seg)].empty())
      return fail(error, f + ": a second file for node " + std::to_string(id) + " (first: " + file_of[static_cast<std::size_t>(seg)] + ")");
    file_of[static_cast<std::size_t>(seg)] = f;
  }
  for (std::size_t s = 0; s < cfg.segments.size(); ++s)
    if (file_of[s].empty())
      return fail(error, "segment " + cfg.segments[s].name + " (node " + std::to_string(cfg.segments[s].node) + "): no recording given");

  out.series.assign(cfg.segments.size(), NodeSeries{});
  std::vector<NodeSeries>& data = out.series;
  for (std::size_t s = 0; s < cfg.segments.size(); ++s) {
    NodeReport& rep = out.nodes[s];
    rep.node = cfg.segments[s].node;
    rep.segment = cfg.segments[s].name;
    rep.file = file_of[s];
    const auto r0 = Clock::now();
    // Read row by row (load_recording refuses an empty file; here a node that never sent is
    // an absent segment, not an error).
    marg_host::Recording rec;
    {
      marg_host::RecordingReader reader;
      if (!reader.open(file_of[s])) return fail(error, reader.error().str());
      marg_host::RecordingRow row;
      while (reader.next(row)) rec.rows.push_back(row);
      if (reader.failed()) return fail(error, reader.error().str());
    }
    std::vector<std::uint32_t> raw;
    std::vector<double> host;
    if (o.clock == ClockMode::Sync && !rec.rows.empty() && !read_sync(sync_path(file_of[s]), raw, host, error)) return false;
    out.read_s += std::chrono::duration<double>(Clock::now() - r0).count();
    rep.samples = rec.rows.size();
    out.samples_total += rec.rows.size();
    if (rec.rows.empty()) continue;  // a node that never sent: absent, reported
    rep.present = true;

    const auto c0 = Clock::now();
    if (o.clock == ClockMode::Sync) {
      const std::vector<std::int64_t> us = unwrap_us(raw, std::llround(rec.rows.front().t_s * 1e6));
      std::vector<double> node_s(us.size());
      for (std::size_t i = 0; i < us.size(); ++i) node_s[i] = static_cast<double>(us[i]) * 1e-6;
      if (!fit_clock(node_s, host, rep.fit, error)) return fail(error, sync_path(file_of[s]) + ": " + error);
    }
    NodeFilter filter;
    if (!filter.init(o, error)) return false;
    NodeSeries& d = data[s];
    d.raw_t_host.reserve(rec.rows.size());
    d.gyr.reserve(rec.rows.size());
    d.acc.reserve(rec.rows.size());
    d.t_host.reserve(rec.rows.size());
    d.q.reserve(rec.rows.size());
    for (const marg_host::RecordingRow& row : rec.rows) filter.feed(row.t_s, rep.fit.host_at(row.t_s), row, d, rep);
    out.compute_s += std::chrono::duration<double>(Clock::now() - c0).count();
  }

  return true;
}

bool calibrate_pose(const BodyConfig& cfg, const std::vector<NodeSeries>& data, const PipelineOptions& o,
                    std::vector<NodeReport>& nodes, PoseCalibration& out, std::string& error) {
  const marg::QuatT<double> nan = marg::QuatT<double>::Constant(std::nan(""));
  out = PoseCalibration{};
  out.pose_q.assign(cfg.segments.size(), nan);
  out.mount.assign(cfg.segments.size(), nan);
  if (data.size() != cfg.segments.size() || nodes.size() != cfg.segments.size())
    return fail(error, "calibration: the data does not match the config");
  const double w0 = cfg.calibration_start_s, w1 = cfg.calibration_start_s + cfg.still_s;
  std::vector<marg::QuatT<double>>& pose_q = out.pose_q;
  for (std::size_t s = 0; s < cfg.segments.size(); ++s) {
    if (!nodes[s].present) continue;
    const NodeSeries& d = data[s];
    const std::string who = "calibration: segment " + cfg.segments[s].name + " (node " + std::to_string(cfg.segments[s].node) + ")";
    Vec3d gsum = Vec3d::Zero();
    std::size_t ng = 0;
    double first = std::nan(""), last = std::nan("");
    for (std::size_t i = 0; i < d.raw_t_host.size(); ++i)
      if (d.raw_t_host[i] >= w0 && d.raw_t_host[i] <= w1) {
        gsum += d.gyr[i];
        ++ng;
        if (std::isnan(first)) first = d.raw_t_host[i];
        last = d.raw_t_host[i];
      }
    std::vector<marg::QuatT<double>> qs;
    for (std::size_t i = 0; i < d.t_host.size(); ++i)
      if (d.t_host[i] >= w0 && d.t_host[i] <= w1) qs.push_back(d.q[i]);
    char buf[256];
    if (ng < 2 || qs.size() < 2 || !(last - first >= 0.9 * cfg.still_s)) {
      std::snprintf(buf, sizeof buf, ": only %.2f s of data in the pose window %.2f … %.2f s (need %.2f s)",
                    ng < 2 ? 0.0 : last - first, w0, w1, 0.9 * cfg.still_s);
      return fail(error, who + buf);
    }
    const Vec3d gmean = gsum / static_cast<double>(ng);
    double gdev = 0.0;
    for (std::size_t i = 0; i < d.raw_t_host.size(); ++i)
      if (d.raw_t_host[i] >= w0 && d.raw_t_host[i] <= w1) gdev = std::max(gdev, (d.gyr[i] - gmean).norm() / kDeg);
    const marg::QuatT<double> qm = mean_quat(qs);
    double spread = 0.0;
    for (const auto& q : qs) spread = std::max(spread, quat_angle_deg(q, qm));
    nodes[s].still_gyro_dps = gdev;
    nodes[s].still_deg = spread;
    if (gdev > o.still_gyro_dps || spread > o.still_deg) {
      std::snprintf(buf, sizeof buf,
                    ": not still in the pose window %.2f … %.2f s: gyro deviation up to %.1f °/s (limit %.1f), orientation spread %.1f° (limit %.1f)",
                    w0, w1, gdev, o.still_gyro_dps, spread, o.still_deg);
      return fail(error, who + buf);
    }
    pose_q[s] = qm;
  }
  const std::size_t base = cfg.heading_segment;
  if (!nodes[base].present)
    return fail(error, "calibration: the heading segment " + cfg.segments[base].name + " has no data");
  const Vec3d fwd = marg::rotation_matrix(pose_q[base]) * cfg.heading_axis;
  if (std::hypot(fwd[0], fwd[1]) < std::sin(30.0 * kDeg))
    return fail(error, "calibration: the heading axis of " + cfg.segments[base].name +
                           "'s sensor is within 60° of vertical in the pose: it cannot give the facing direction");
  out.heading_deg = std::atan2(fwd[1], fwd[0]) / kDeg;
  const marg::QuatT<double> pose = pose_frame(out.heading_deg * kDeg);
  for (std::size_t s = 0; s < cfg.segments.size(); ++s) {
    if (!nodes[s].present) continue;
    out.mount[s] = marg::quat_mul(marg::quat_conj(pose_q[s]), pose);
    nodes[s].mount_deg = quat_angle_deg(out.mount[s], marg::quat_identity<double>());
  }
  return true;
}

namespace {

/// Linear interpolation of a series (t increasing) at time t; false where t is outside it or
/// its neighbours are further apart than max_gap_s.
bool interpolate(const std::vector<double>& ts, const std::vector<Vec3d>& v, double t, double max_gap_s, Vec3d& out) {
  const auto it = std::lower_bound(ts.begin(), ts.end(), t);
  if (it == ts.end()) return false;
  const std::size_t i = static_cast<std::size_t>(it - ts.begin());
  if (ts[i] == t) {
    out = v[i];
    return true;
  }
  if (i == 0 || ts[i] - ts[i - 1] > max_gap_s) return false;
  const double a = (t - ts[i - 1]) / (ts[i] - ts[i - 1]);
  out = (1.0 - a) * v[i - 1] + a * v[i];
  return true;
}

/// The segment frame (columns X, Y, Z in sensor coordinates) from its up and its hinge axis.
marg::QuatT<double> hinge_mount(const Vec3d& up, const Vec3d& axis) {
  const Vec3d y = up.normalized();
  const Vec3d z = (axis - axis.dot(y) * y).normalized();
  Mat3d m;
  m.col(0) = y.cross(z);
  m.col(1) = y;
  m.col(2) = z;
  return marg::quat_from_matrix(m);
}

}  // namespace

namespace {

/// Both axes to the subject's right, as the pose's Z: then they are one physical axis with one
/// sign, and the flexion rate is ω₂·j₂ − ω₁·j₁.
void sign_axes(const JointConfig& j, const PoseCalibration& cal, FunctionalReport& rep) {
  const Vec3d zp = marg::rotation_matrix(cal.mount[j.parent]).col(2);
  const Vec3d zc = marg::rotation_matrix(cal.mount[j.child]).col(2);
  if (rep.axis_parent.dot(zp) < 0.0) rep.axis_parent = -rep.axis_parent;
  if (rep.axis_child.dot(zc) < 0.0) rep.axis_child = -rep.axis_child;
}

bool segments_calibrated(const JointConfig& j, const std::vector<NodeReport>& nodes, const PoseCalibration& cal) {
  return nodes[j.parent].present && nodes[j.child].present && cal.mount[j.parent].allFinite() &&
         cal.mount[j.child].allFinite();
}

}  // namespace

bool estimate_functional_axes(const BodyConfig& cfg, const std::vector<NodeSeries>& data, const PipelineOptions& o,
                              const std::vector<NodeReport>& nodes, PoseCalibration& cal, std::string& error) {
  cal.functional.clear();
  if (!o.functional) return true;
  for (const JointConfig& j : cfg.joints) {
    if (!j.functional()) continue;
    FunctionalReport rep;
    rep.joint = j.name;
    if (!segments_calibrated(j, nodes, cal)) {
      rep.reason = "a segment has no data";
      cal.functional.push_back(rep);
      continue;
    }
    char buf[320];
    const std::string who = "calibration: functional, joint " + j.name + ": ";
    const NodeSeries& dp = data[j.parent];
    const NodeSeries& dc = data[j.child];
    // Paired gyro samples: the parent's, with the child's interpolated to the same instants.
    std::vector<Vec3d> g1, g2;
    std::vector<double> t1;
    for (std::size_t i = 0; i < dp.raw_t_host.size(); ++i) {
      const double t = dp.raw_t_host[i];
      if (t < j.flexion_start_s || t > j.flexion_end_s) continue;
      Vec3d w2;
      if (!interpolate(dc.raw_t_host, dc.gyr, t, o.max_gap_s, w2)) continue;
      g1.push_back(dp.gyr[i]);
      g2.push_back(w2);
      t1.push_back(t);
    }
    HingeAxisResult ax;
    std::string why;
    const bool ok = estimate_hinge_axis(g1, g2, o.functional_opts.axis, ax, why);
    rep.samples = g1.size();
    if (!ok) {
      std::snprintf(buf, sizeof buf, " in the flexion window %.2f … %.2f s", j.flexion_start_s, j.flexion_end_s);
      return fail(error, who + why + buf);
    }
    rep.axis_parent = ax.j1;
    rep.axis_child = ax.j2;
    sign_axes(j, cal, rep);
    rep.residual_dps = ax.residual_dps;
    rep.conditioning = ax.conditioning;
    double flex = 0.0, lo = 0.0, hi = 0.0;
    for (std::size_t i = 1; i < g1.size(); ++i) {
      const double dt = t1[i] - t1[i - 1];
      if (dt > o.max_gap_s) continue;
      const double r0 = g2[i - 1].dot(rep.axis_child) - g1[i - 1].dot(rep.axis_parent);
      const double r1 = g2[i].dot(rep.axis_child) - g1[i].dot(rep.axis_parent);
      flex += 0.5 * (r0 + r1) * dt;
      lo = std::min(lo, flex);
      hi = std::max(hi, flex);
    }
    rep.flexion_range_deg = (hi - lo) / kDeg;
    if (rep.flexion_range_deg < o.functional_opts.min_flexion_deg) {
      std::snprintf(buf, sizeof buf, "too little flexion in the window %.2f … %.2f s: %.1f° seen, need %.1f°",
                    j.flexion_start_s, j.flexion_end_s, rep.flexion_range_deg, o.functional_opts.min_flexion_deg);
      return fail(error, who + buf);
    }
    if (rep.conditioning < o.functional_opts.min_conditioning) {
      std::snprintf(buf, sizeof buf,
                    "the axis is not determined in the window %.2f … %.2f s (conditioning %.2g, need %.2g): move the %s too while flexing",
                    j.flexion_start_s, j.flexion_end_s, rep.conditioning, o.functional_opts.min_conditioning,
                    cfg.segments[j.parent].name.c_str());
      return fail(error, who + buf);
    }
    rep.applied = true;
    cal.functional.push_back(rep);
  }
  return true;
}

bool apply_functional_axes(const BodyConfig& cfg, const std::vector<NodeSeries>& data, std::vector<NodeReport>& nodes,
                           PoseCalibration& cal, std::string& error) {
  const double p0 = cfg.calibration_start_s, p1 = cfg.calibration_start_s + cfg.still_s;
  for (FunctionalReport& rep : cal.functional) {
    if (!rep.applied) continue;
    const JointConfig* jp = nullptr;
    for (const JointConfig& j : cfg.joints)
      if (j.name == rep.joint) jp = &j;
    if (jp == nullptr) return fail(error, "calibration: functional: no joint " + rep.joint + " in the config");
    const JointConfig& j = *jp;
    const std::string who = "calibration: functional, joint " + j.name + ": ";
    if (!segments_calibrated(j, nodes, cal)) {
      rep.applied = false;
      rep.reason = "a segment has no data in this pose";
      continue;
    }
    sign_axes(j, cal, rep);
    // Each segment's up from its accelerometer in the pose window (still: gravity alone).
    const std::size_t segs[2] = {j.parent, j.child};
    const Vec3d axes[2] = {rep.axis_parent, rep.axis_child};
    double* change[2] = {&rep.parent_change_deg, &rep.child_change_deg};
    for (int k = 0; k < 2; ++k) {
      const NodeSeries& d = data[segs[k]];
      Vec3d sum = Vec3d::Zero();
      for (std::size_t i = 0; i < d.raw_t_host.size() && i < d.acc.size(); ++i)
        if (d.raw_t_host[i] >= p0 && d.raw_t_host[i] <= p1) sum += d.acc[i];
      if (!(sum.norm() > 0.0))
        return fail(error, who + "no accelerometer samples of " + cfg.segments[segs[k]].name + " in the pose window");
      const Vec3d up = sum.normalized();
      if (std::fabs(up.dot(axes[k])) > std::cos(30.0 * kDeg))
        return fail(error, who + "the axis found is within 30° of " + cfg.segments[segs[k]].name +
                               "'s vertical in the pose: not a flexion axis");
      const marg::QuatT<double> m = hinge_mount(up, axes[k]);
      *change[k] = quat_angle_deg(m, cal.mount[segs[k]]);
      cal.mount[segs[k]] = m;
      nodes[segs[k]].mount_deg = quat_angle_deg(m, marg::quat_identity<double>());
    }
  }
  return true;
}

bool calibrate_functional(const BodyConfig& cfg, const std::vector<NodeSeries>& data, const PipelineOptions& o,
                          std::vector<NodeReport>& nodes, PoseCalibration& cal, std::string& error) {
  return estimate_functional_axes(cfg, data, o, nodes, cal, error) && apply_functional_axes(cfg, data, nodes, cal, error);
}

bool calibrate_segments(const BodyConfig& cfg, const std::vector<NodeSeries>& data, const PipelineOptions& o,
                        std::vector<NodeReport>& nodes, PoseCalibration& out, std::string& error) {
  return calibrate_pose(cfg, data, o, nodes, out, error) && calibrate_functional(cfg, data, o, nodes, out, error);
}

void joint_row(const BodyConfig& cfg, const PoseCalibration& cal, const std::vector<marg::QuatT<double>>& seg_q,
               std::vector<double>& angles_deg) {
  std::size_t n = 0;
  for (const JointConfig& j : cfg.joints) n += j.angles.size();
  angles_deg.assign(n, std::nan(""));
  std::size_t col = 0;
  for (const JointConfig& j : cfg.joints) {
    const marg::QuatT<double>& qp = seg_q[j.parent];
    const marg::QuatT<double>& qc = seg_q[j.child];
    if (cal.mount[j.parent].allFinite() && cal.mount[j.child].allFinite() && qp.allFinite() && qc.allFinite()) {
      const std::vector<double> a = joint_angles(j.type, j.side, marg::quat_mul(qp, cal.mount[j.parent]),
                                                 marg::quat_mul(qc, cal.mount[j.child]));
      for (std::size_t i = 0; i < j.angles.size(); ++i) angles_deg[col + i] = a[j.angles[i]] / kDeg;
    }
    col += j.angles.size();
  }
}

namespace {

// The heading correction (heading.hpp) on the grid's sensor orientations, joint by joint in
// config order, so a child is corrected against its parent as already corrected.
void correct_headings(const BodyConfig& cfg, const PoseCalibration& cal, const PipelineOptions& o, PipelineResult& out) {
  const std::size_t rows = out.grid_s.size();
  for (const JointConfig& j : cfg.joints) {
    HeadingReport rep;
    rep.joint = j.name;
    Vec3d ea, eb;
    if (!heading_constraint_axes(j, ea, eb, rep.reason)) {
      out.heading.push_back(rep);
      continue;
    }
    const Quatd mp = cal.mount[j.parent], mc = cal.mount[j.child];
    std::vector<Vec3d> a(rows, Vec3d::Constant(std::nan(""))), b = a;
    if (mp.allFinite() && mc.allFinite())
      for (std::size_t g = 0; g < rows; ++g) {
        const Quatd qp = out.sensor_q[g][j.parent], qc = out.sensor_q[g][j.child];
        if (!qp.allFinite() || !qc.allFinite()) continue;
        a[g] = marg::rotate_to_earth(marg::quat_mul(qp, mp), ea);
        b[g] = marg::rotate_to_earth(marg::quat_mul(qc, mc), eb);
      }
    std::vector<double> delta;
    const double rate = rows > 1 ? 1.0 / (out.grid_s[1] - out.grid_s[0]) : o.rate_hz;
    estimate_heading_offsets(j.kind, a, b, rate, o.heading, delta, rep);
    for (std::size_t g = 0; g < rows; ++g) {
      Quatd& qc = out.sensor_q[g][j.child];
      if (qc.allFinite()) qc = marg::quat_mul(heading_rotation(delta[g]), qc);
    }
    out.heading.push_back(rep);
  }
}

}  // namespace

bool finish_pipeline(const BodyConfig& cfg, const PreparedCapture& prep, const PipelineOptions& o,
                     PipelineResult& out, std::string& error) {
  out = PipelineResult{};
  out.nodes = prep.nodes;
  out.samples_total = prep.samples_total;
  out.compute_s = prep.compute_s;
  out.read_s = prep.read_s;
  const std::vector<NodeSeries>& data = prep.series;
  if (data.size() != cfg.segments.size()) return fail(error, "prepared capture does not match the config");
  const auto c1 = Clock::now();
  // The grid: multiples of 1/rate over the span of all nodes.
  double t_lo = std::numeric_limits<double>::infinity(), t_hi = -t_lo;
  for (const NodeSeries& d : data)
    if (!d.t_host.empty()) {
      t_lo = std::min(t_lo, d.t_host.front());
      t_hi = std::max(t_hi, d.t_host.back());
    }
  if (!(t_hi > t_lo)) return fail(error, "no node has any orientation output");
  const long k0 = static_cast<long>(std::ceil(t_lo * o.rate_hz - 1e-9));
  const long k1 = static_cast<long>(std::floor(t_hi * o.rate_hz + 1e-9));
  for (long k = k0; k <= k1; ++k) out.grid_s.push_back(static_cast<double>(k) / o.rate_hz);
  std::vector<std::vector<marg::QuatT<double>>> seg_q(cfg.segments.size());
  for (std::size_t s = 0; s < cfg.segments.size(); ++s)
    seg_q[s] = resample_slerp(data[s].t_host, data[s].q, out.grid_s, o.max_gap_s, &out.nodes[s].gaps);

  PoseCalibration cal;
  if (!calibrate_segments(cfg, data, o, out.nodes, cal, error)) return false;
  out.heading_deg = cal.heading_deg;
  out.functional = cal.functional;

  out.sensor_q.assign(out.grid_s.size(), std::vector<marg::QuatT<double>>(cfg.segments.size()));
  for (std::size_t g = 0; g < out.grid_s.size(); ++g)
    for (std::size_t s = 0; s < cfg.segments.size(); ++s) out.sensor_q[g][s] = seg_q[s][g];
  if (o.heading_correction) correct_headings(cfg, cal, o, out);

  // Joint angles on the grid.
  out.columns = cfg.joint_columns();
  out.angles_deg.assign(out.grid_s.size(), std::vector<double>(out.columns.size(), std::nan("")));
  for (std::size_t g = 0; g < out.grid_s.size(); ++g) joint_row(cfg, cal, out.sensor_q[g], out.angles_deg[g]);
  out.compute_s += std::chrono::duration<double>(Clock::now() - c1).count();
  out.pose_q = cal.pose_q;
  out.pose_t_s = cfg.calibration_start_s + 0.5 * cfg.still_s;
  return true;
}

bool run_pipeline(const BodyConfig& cfg, const std::vector<std::string>& files, const PipelineOptions& o,
                  PipelineResult& out, std::string& error) {
  PreparedCapture prep;
  return prepare_capture(cfg, files, o, prep, error) && finish_pipeline(cfg, prep, o, out, error);
}

bool write_outputs(const BodyConfig& cfg, const PipelineResult& r, const std::string& dir, std::string& error) {
  const std::string jp = dir + "/joints.csv";
  std::FILE* f = std::fopen(jp.c_str(), "w");
  if (f == nullptr) return fail(error, "cannot write " + jp);
  std::fputs("t", f);
  for (const std::string& c : r.columns) std::fprintf(f, ",%s", c.c_str());
  std::fputc('\n', f);
  for (std::size_t g = 0; g < r.grid_s.size(); ++g) {
    std::fprintf(f, "%.6f", r.grid_s[g]);
    for (double a : r.angles_deg[g]) {
      if (std::isfinite(a)) std::fprintf(f, ",%.4f", a + 0.0);
      else std::fputs(",nan", f);
    }
    std::fputc('\n', f);
  }
  if (std::ferror(f) != 0 || std::fclose(f) != 0) return fail(error, "write error on " + jp);

  StoTable t;
  t.data_rate_hz = r.grid_s.size() > 1 ? 1.0 / (r.grid_s[1] - r.grid_s[0]) : 1.0;
  for (const SegmentConfig& s : cfg.segments) t.labels.push_back(s.opensim_body + "_imu");
  t.time_s = r.grid_s;
  t.quats = r.sensor_q;
  if (!write_sto(dir + "/orientations.sto", t, error)) return false;
  StoTable c;
  c.data_rate_hz = t.data_rate_hz;
  c.labels = t.labels;
  c.time_s = {r.pose_t_s};
  c.quats = {r.pose_q};
  return write_sto(dir + "/calibration.sto", c, error);
}

}  // namespace marg_body
