// Joint-angle scoring (joints.hpp).
#include "marg_eval/joints.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>

#include "marg_host/text.hpp"

namespace marg_eval {
namespace {

/// a in (-180, 180]; non-finite stays non-finite (no loop: an inf cell once hung here).
double wrap180(double a) {
  if (!std::isfinite(a)) return a;
  double r = std::remainder(a, 360.0);  // [-180, 180]
  if (r <= -180.0) r += 360.0;
  return r;
}

}  // namespace

bool read_joint_table(const std::string& path, JointTable& out, std::string& error) {
  out = JointTable{};
  std::ifstream f(path);
  if (!f) {
    error = path + ": cannot open";
    return false;
  }
  std::string line;
  std::size_t n = 0;
  if (!std::getline(f, line)) {
    error = path + ":1: empty file";
    return false;
  }
  ++n;
  const std::vector<std::string> head = marg_host::split_fields(line, ',');
  if (head.size() < 2 || head[0] != "t") {
    error = path + ":1: the header must be t,<joint>_<angle>,...";
    return false;
  }
  out.columns.assign(head.begin() + 1, head.end());
  while (std::getline(f, line)) {
    ++n;
    if (line.empty()) continue;
    const std::vector<std::string> cells = marg_host::split_fields(line, ',');
    if (cells.size() != head.size()) {
      error = path + ":" + std::to_string(n) + ": " + std::to_string(cells.size()) + " cells, expected " + std::to_string(head.size());
      return false;
    }
    std::vector<double> row(cells.size());
    for (std::size_t i = 0; i < cells.size(); ++i) {
      char* end = nullptr;
      errno = 0;
      row[i] = std::strtod(cells[i].c_str(), &end);
      if (cells[i].empty() || *end != '\0') {
        error = path + ":" + std::to_string(n) + ": '" + cells[i] + "' is not a number";
        return false;
      }
      // nan marks a gap (marg-body writes it); an infinite angle is no angle.
      if (std::isinf(row[i])) {
        error = path + ":" + std::to_string(n) + ": '" + cells[i] + "' is infinite (a gap is nan)";
        return false;
      }
    }
    if (!std::isfinite(row[0]) || (!out.t.empty() && !(row[0] > out.t.back()))) {
      error = path + ":" + std::to_string(n) + ": time does not increase";
      return false;
    }
    out.t.push_back(row[0]);
    out.v.emplace_back(row.begin() + 1, row.end());
  }
  return true;
}

bool score_joints(const JointTable& est, const JointTable& truth, double t_from, std::vector<JointScore>& out,
                  std::vector<std::string>& unmatched, std::string& error) {
  out.clear();
  unmatched.clear();
  for (std::size_t c = 0; c < est.columns.size(); ++c) {
    std::size_t tc = truth.columns.size();
    for (std::size_t k = 0; k < truth.columns.size(); ++k)
      if (truth.columns[k] == est.columns[c]) tc = k;
    if (tc == truth.columns.size()) {
      unmatched.push_back(est.columns[c]);
      continue;
    }
    JointScore s;
    s.column = est.columns[c];
    double sum = 0.0;
    std::size_t j = 0;
    for (std::size_t r = 0; r < est.t.size(); ++r) {
      const double t = est.t[r];
      if (t < t_from) continue;
      if (truth.t.size() < 2 || t < truth.t.front() || t > truth.t.back()) {
        ++s.skipped;
        continue;
      }
      while (j + 2 < truth.t.size() && truth.t[j + 1] < t) ++j;
      const double a = truth.v[j][tc], b = truth.v[j + 1][tc];
      const double u = (t - truth.t[j]) / (truth.t[j + 1] - truth.t[j]);
      const double ref = a + u * wrap180(b - a);
      const double e = est.v[r][c];
      if (!std::isfinite(e) || !std::isfinite(ref)) {
        ++s.skipped;
        continue;
      }
      const double d = wrap180(e - ref);
      sum += d * d;
      s.max_abs_deg = std::max(s.max_abs_deg, std::fabs(d));
      ++s.rows;
    }
    s.rmse_deg = s.rows > 0 ? std::sqrt(sum / static_cast<double>(s.rows)) : std::numeric_limits<double>::quiet_NaN();
    out.push_back(s);
  }
  if (out.empty()) {
    error = "no column of the estimate is in the truth";
    return false;
  }
  return true;
}

int joints_mode(const std::string& est_path, const std::string& truth_path, double t_from, bool csv,
                std::ostream& out, std::ostream& err) {
  JointTable est, truth;
  std::string error;
  std::vector<JointScore> scores;
  std::vector<std::string> unmatched;
  if (!read_joint_table(est_path, est, error) || !read_joint_table(truth_path, truth, error) ||
      !score_joints(est, truth, t_from, scores, unmatched, error)) {
    err << "marg-eval: " << error << "\n";
    return 1;
  }
  char buf[256];
  double mean = 0.0;
  std::size_t n = 0;
  if (csv) out << "angle,rmse_deg,max_abs_deg,rows,skipped\n";
  for (const JointScore& s : scores) {
    if (csv) std::snprintf(buf, sizeof buf, "%s,%.3f,%.3f,%zu,%zu\n", s.column.c_str(), s.rmse_deg, s.max_abs_deg, s.rows, s.skipped);
    else std::snprintf(buf, sizeof buf, "%-28s RMSE %8.3f deg   max %8.3f deg   rows %zu (skipped %zu)\n", s.column.c_str(), s.rmse_deg, s.max_abs_deg, s.rows, s.skipped);
    out << buf;
    if (std::isfinite(s.rmse_deg)) {
      mean += s.rmse_deg;
      ++n;
    }
  }
  const double m = n ? mean / static_cast<double>(n) : std::nan("");
  if (csv) std::snprintf(buf, sizeof buf, "mean,%.3f,,,\n", m);
  else std::snprintf(buf, sizeof buf, "%-28s RMSE %8.3f deg   (%zu angles)\n", "mean", m, n);
  out << buf;
  for (const std::string& u : unmatched) out << "not in the truth: " << u << "\n";
  return 0;
}

}  // namespace marg_eval
