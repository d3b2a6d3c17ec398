// marg-recv --body (body_out.hpp).
#include "marg_recv/body_out.hpp"

#include <cmath>

#include "marg_recv/receiver.hpp"

namespace marg_recv {
namespace {
constexpr std::uint32_t kMagStale = 1u << 6;  // docs/protocol.md: the magnetometer value is the last one
}  // namespace

BodyOutput::~BodyOutput() {
  if (out_ != nullptr) std::fclose(out_);
}

bool BodyOutput::open(const std::string& config_path, const std::string& out_path, double max_gap_s,
                      std::string& error) {
  if (!marg_body::load_body_config(config_path, cfg_, error)) return false;
  marg_body::PipelineOptions o;
  o.max_gap_s = max_gap_s;
  if (!body_.init(cfg_, o, /*wait_s=*/2.0 * max_gap_s, error)) return false;
  out_ = std::fopen(out_path.c_str(), "w");
  if (out_ == nullptr) {
    error = "--body-out " + out_path + ": cannot create";
    return false;
  }
  out_path_ = out_path;
  std::fputs("t", out_);
  for (const std::string& c : cfg_.joint_columns()) std::fprintf(out_, ",%s", c.c_str());
  std::fputc('\n', out_);
  return true;
}

void BodyOutput::on_sample(const Sample& s, double t_host) {
  if (!s.has_raw) {
    ++no_raw_;
    return;
  }
  marg_host::RecordingRow row;
  row.t_s = static_cast<double>(s.t_us) * 1e-6;
  for (int k = 0; k < 3; ++k) {
    row.gyr[k] = s.gyr_rad_s[k];
    row.acc[k] = s.acc_m_s2[k];
    row.mag[k] = s.mag_uT[k];
  }
  row.mag_new = (s.flags & kMagStale) != 0u ? 0 : 1;
  body_.add(s.node, row.t_s, t_host, row);
}

void BodyOutput::write(const std::vector<marg_body::LiveRow>& rows) {
  if (out_ == nullptr) return;
  for (const marg_body::LiveRow& r : rows) {
    std::fprintf(out_, "%.6f", r.t_s);
    for (double a : r.angles_deg) {
      if (std::isfinite(a)) std::fprintf(out_, ",%.4f", a + 0.0);
      else std::fputs(",nan", out_);
    }
    std::fputc('\n', out_);
  }
  for (const marg_body::LiveRow& r : rows) {
    // One row per 0.1 s (the grid is a multiple of it at the default 100 Hz; at other rates
    // the rows nearest to the 0.1 s marks are not picked out, the plots start empty then).
    const double k = r.t_s * 10.0;
    if (std::fabs(k - std::round(k)) > 1e-6) continue;
    plot_.push_back(marg_body::LiveRow{r.t_s, r.angles_deg, {}});
  }
  if (!rows.empty()) {
    last_ = rows.back();
    while (!plot_.empty() && plot_.front().t_s < last_.t_s - kPlotS) plot_.pop_front();
  }
  if (!rows.empty() && std::ferror(out_) != 0) write_failed_ = true;
}

void BodyOutput::report_calibration(bool ok, const std::string& error) {
  if (reported_ == body_.poses_accepted() + body_.poses_refused()) return;
  reported_ = body_.poses_accepted() + body_.poses_refused();
  if (!ok) {
    refusal_ = error;
    std::fprintf(stderr, "marg-recv: body: %s; %s\n", error.c_str(),
                 body_.calibrated() ? "the previous calibration goes on" : "no joint angles");
    return;
  }
  refusal_.clear();
  for (const marg_body::NodeReport& n : body_.nodes()) {
    if (!n.present)
      std::fprintf(stderr, "marg-recv: body: node %d %s: no data in the pose; its joints stay empty\n", n.node,
                   n.segment.c_str());
    else
      std::fprintf(stderr, "marg-recv: body: node %d %s: pose gyro dev %.2f dps, spread %.2f deg, mount %.1f deg\n",
                   n.node, n.segment.c_str(), n.still_gyro_dps, n.still_deg, n.mount_deg);
  }
  for (const marg_body::FunctionalReport& f : body_.functional()) {
    if (!f.applied)
      std::fprintf(stderr, "marg-recv: body: functional %s not applied: %s (the pose's mounting kept)\n", f.joint.c_str(),
                   f.reason.c_str());
    else
      std::fprintf(stderr,
                   "marg-recv: body: functional %s: residual %.2f dps, conditioning %.3g, flexion range %.1f deg, "
                   "mountings moved %.1f / %.1f deg\n",
                   f.joint.c_str(), f.residual_dps, f.conditioning, f.flexion_range_deg, f.parent_change_deg,
                   f.child_change_deg);
  }
  std::fprintf(stderr, "marg-recv: body: calibrated, heading in the pose %.1f deg from north towards west\n",
               body_.heading_deg());
}

bool BodyOutput::calibrate_now(double now, double in_s, std::string& error) {
  if (!(in_s >= 0.0 && in_s <= 60.0)) {
    error = "the pose window must start within 0 … 60 s from now";
    return false;
  }
  if (!body_.request_pose(now, now + in_s, error)) return false;
  std::fprintf(stderr, "marg-recv: body: pose window requested: %.3f … %.3f s\n", body_.pose_start_s(),
               body_.pose_end_s());
  return true;
}

void BodyOutput::poll(double now) {
  std::vector<marg_body::LiveRow> rows;
  std::string error;
  const bool ok = body_.poll(now, rows, error);
  report_calibration(ok, error);
  write(rows);
}

void BodyOutput::flush() {
  if (out_ != nullptr) std::fflush(out_);
}

bool BodyOutput::finish() {
  std::vector<marg_body::LiveRow> rows;
  std::string error;
  const bool ok = body_.finish(rows, error);
  report_calibration(ok, error);
  write(rows);
  if (out_ != nullptr) {
    if (std::fclose(out_) != 0) write_failed_ = true;
    out_ = nullptr;
  }
  if (write_failed_) std::fprintf(stderr, "marg-recv: body: writing %s failed\n", out_path_.c_str());
  return !write_failed_;
}

namespace {
std::string num(const char* f, double v) {
  if (!std::isfinite(v)) return "null";
  char b[48];
  std::snprintf(b, sizeof b, f, v + 0.0);
  return b;
}
}  // namespace

std::string BodyOutput::json(double now) const {
  const double start = body_.pose_start_s(), end = body_.pose_end_s();
  std::string state, say;
  char b[256];
  if (body_.pose_pending() && now < start) {
    state = "waiting";
    std::snprintf(b, sizeof b, "get ready: in %.1f s, hold the N-pose still for %.1f s", start - now, cfg_.still_s);
    say = b;
  } else if (body_.pose_pending() && now < end) {
    state = "hold";
    std::snprintf(b, sizeof b, "hold the N-pose still for %.1f s: %.1f s to go", cfg_.still_s, end - now);
    say = b;
  } else if (body_.pose_pending() && body_.functional_pending() && now < body_.calibration_due_s()) {
    // The functional step: the flexion window running now, else the next one.
    state = "flex";
    const marg_body::JointConfig* next = nullptr;
    std::size_t k_next = 0;
    for (std::size_t k = 0; k < cfg_.joints.size(); ++k) {
      const marg_body::JointConfig& jc = cfg_.joints[k];
      if (jc.functional() && now < jc.flexion_end_s && (next == nullptr || jc.flexion_end_s < next->flexion_end_s)) {
        next = &jc;
        k_next = k;
      }
    }
    if (next == nullptr) {
      say = "pose held: the flexion windows are over";
    } else if (now < next->flexion_start_s) {
      std::snprintf(b, sizeof b, "get ready: in %.1f s, flex %s three times, swinging %s too", next->flexion_start_s - now,
                    next->name.c_str(), cfg_.segments[next->parent].name.c_str());
      say = b;
    } else {
      const marg_body::FlexionProgress& fp = body_.flexion_progress()[k_next];
      std::snprintf(b, sizeof b, "flex %s three times, swinging %s too: %.1f s to go (%d flexions, %.0f deg seen)",
                    next->name.c_str(), cfg_.segments[next->parent].name.c_str(), next->flexion_end_s - now,
                    fp.flexions, fp.seen_deg);
      say = b;
    }
  } else if (body_.pose_pending()) {
    state = "checking";
    say = "pose window over: the calibration runs once every node's data has passed it";
  } else if (body_.refused()) {
    state = "refused";
    say = "pose refused: " + refusal_ +
          (body_.calibrated() ? "; the joint angles go on with the previous calibration"
                              : "; no joint angles (calibrate now to try again)");
  } else {
    state = "accepted";
    std::snprintf(b, sizeof b, "pose accepted: the subject faces %.1f deg from north towards west",
                  body_.heading_deg() + 0.0);
    say = b;
    for (const marg_body::FunctionalReport& f : body_.functional()) {
      if (f.applied)
        std::snprintf(b, sizeof b, "; %s axis from its flexion: range %.1f deg, residual %.2f dps", f.joint.c_str(),
                      f.flexion_range_deg, f.residual_dps);
      else
        std::snprintf(b, sizeof b, "; %s: no functional step (%s)", f.joint.c_str(), f.reason.c_str());
      say += b;
    }
  }
  std::string j = "{\"state\":" + json_string(state) + ",\"instruction\":" + json_string(say) +
                  ",\"reason\":" + json_string(refusal_) + ",\"now_s\":" + num("%.3f", now) +
                  ",\"pose_start_s\":" + num("%.3f", start) + ",\"pose_end_s\":" + num("%.3f", end) +
                  ",\"heading_deg\":" + num("%.2f", body_.calibrated() ? body_.heading_deg() : NAN) +
                  ",\"rows\":" + std::to_string(body_.rows()) +
                  ",\"poses_accepted\":" + std::to_string(body_.poses_accepted()) +
                  ",\"poses_refused\":" + std::to_string(body_.poses_refused()) + ",\"segments\":[";
  for (std::size_t s = 0; s < cfg_.segments.size(); ++s) {
    const marg_body::NodeReport& r = body_.nodes()[s];
    j += std::string(s ? "," : "") + "{\"name\":" + json_string(cfg_.segments[s].name) +
         ",\"node\":" + std::to_string(cfg_.segments[s].node) + ",\"present\":" + (r.present ? "true" : "false") +
         ",\"samples\":" + std::to_string(r.samples) + ",\"restarts\":" + std::to_string(r.restarts) +
         ",\"mount_deg\":" + num("%.1f", body_.calibrated() && r.present ? r.mount_deg : NAN) + "}";
  }
  // Per joint with a flexion window: the window, the progress seen in it, the step's outcome.
  j += "],\"functional\":[";
  bool first = true;
  for (std::size_t k = 0; k < cfg_.joints.size(); ++k) {
    const marg_body::JointConfig& jc = cfg_.joints[k];
    if (!jc.functional()) continue;
    const marg_body::FlexionProgress& fp = body_.flexion_progress()[k];
    const marg_body::FunctionalReport* rep = nullptr;
    for (const marg_body::FunctionalReport& f : body_.functional())
      if (f.joint == jc.name) rep = &f;
    const bool decided = !body_.functional_pending() && rep != nullptr;
    j += std::string(first ? "" : ",") + "{\"joint\":" + json_string(jc.name) + ",\"start_s\":" +
         num("%.3f", jc.flexion_start_s) + ",\"end_s\":" + num("%.3f", jc.flexion_end_s) +
         ",\"flexions\":" + std::to_string(fp.flexions) + ",\"seen_deg\":" + num("%.1f", fp.seen_deg) +
         ",\"applied\":" + (decided ? (rep->applied ? "true" : "false") : "null") +
         ",\"range_deg\":" + num("%.1f", decided && rep->applied ? rep->flexion_range_deg : NAN) +
         ",\"residual_dps\":" + num("%.2f", decided && rep->applied ? rep->residual_dps : NAN) + "}";
    first = false;
  }
  j += "],\"joints\":[";
  for (std::size_t k = 0; k < cfg_.joints.size(); ++k)
    j += std::string(k ? "," : "") + "{\"name\":" + json_string(cfg_.joints[k].name) +
         ",\"parent\":" + std::to_string(cfg_.joints[k].parent) + ",\"child\":" + std::to_string(cfg_.joints[k].child) +
         "}";
  j += "],\"columns\":[";
  const std::vector<std::string> cols = cfg_.joint_columns();
  for (std::size_t c = 0; c < cols.size(); ++c) j += std::string(c ? "," : "") + json_string(cols[c]);
  j += "],\"row\":";
  if (last_.angles_deg.empty()) return j + "null}";
  // The same digits as --body-out's row (so the page's readouts are that file's values).
  j += "{\"t\":" + num("%.6f", last_.t_s) + ",\"angles\":[";
  for (std::size_t c = 0; c < last_.angles_deg.size(); ++c) j += std::string(c ? "," : "") + num("%.4f", last_.angles_deg[c]);
  j += "],\"q\":[";
  for (std::size_t s = 0; s < last_.segment_q.size(); ++s) {
    const auto& q = last_.segment_q[s];
    j += s ? "," : "";
    if (!q.allFinite()) {
      j += "null";
      continue;
    }
    std::snprintf(b, sizeof b, "[%.6f,%.6f,%.6f,%.6f]", q[0], q[1], q[2], q[3]);
    j += b;
  }
  return j + "]}}";
}

std::string BodyOutput::history_json() const {
  std::string j = "{\"rows\":[";
  for (std::size_t i = 0; i < plot_.size(); ++i) {
    j += (i ? ",[" : "[") + num("%.6f", plot_[i].t_s);
    for (double a : plot_[i].angles_deg) j += "," + num("%.4f", a);
    j += "]";
  }
  return j + "]}";
}

void BodyOutput::print_summary() const {
  std::fprintf(stderr,
               "marg-recv: body: calibrated=%d refused=%d rows=%zu unknown_node_samples=%zu stale_samples=%zu "
               "stepped_back_samples=%zu late_samples=%zu frames_without_raw=%zu poses_accepted=%zu poses_refused=%zu\n",
               body_.calibrated() ? 1 : 0, body_.refused() ? 1 : 0, body_.rows(), body_.unknown_samples(),
               body_.stale_samples(), body_.stepped_back_samples(), body_.late_samples(), no_raw_,
               body_.poses_accepted(), body_.poses_refused());
}

}  // namespace marg_recv
