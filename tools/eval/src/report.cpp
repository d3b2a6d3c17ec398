// Table, CSV and markdown output, see report.hpp.
#include "marg_eval/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "marg_eval/filters.hpp"

namespace marg_eval {
namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string fmt(double v, int decimals) {
  if (!std::isfinite(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const auto c = s.find(',', start);
    std::string f = s.substr(start, c == std::string::npos ? std::string::npos : c - start);
    while (!f.empty() && (f.back() == '\r' || f.back() == ' ')) f.pop_back();
    while (!f.empty() && f.front() == ' ') f.erase(f.begin());
    out.push_back(f);
    if (c == std::string::npos) return out;
    start = c + 1;
  }
}

bool to_number(const std::string& s, double& v) {
  if (s == "nan") {
    v = kNaN;
    return true;
  }
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size();
}

// ---- published reference values ----------------------------------------------------------

struct Reference {
  std::string label;
  std::map<std::string, marg_host::SampleError> by_trial;  // only total/heading/inclination
};

// Reads the columns <prefix>...total_deg, <prefix>heading_deg, <prefix>inclination_deg.
// `inclination_only`: a table with just <prefix>inclination_deg (VQF's 6D column).
bool read_reference(const std::string& path, const std::string& prefix, const std::string& label,
                    Reference& ref, std::string& error, bool inclination_only = false) {
  std::ifstream in(path);
  if (!in) return false;  // absent: the table goes without it
  ref.label = label;
  std::string line;
  if (!std::getline(in, line)) {
    error = path + ": empty";
    return false;
  }
  const auto head = split(line);
  int c_trial = -1, c_total = -1, c_heading = -1, c_incl = -1;
  for (std::size_t i = 0; i < head.size(); ++i) {
    const std::string& h = head[i];
    const int idx = static_cast<int>(i);
    if (h == "trial") c_trial = idx;
    if (h.rfind(prefix, 0) != 0) continue;
    const auto ends = [&](const char* suf) {
      const std::string s(suf);
      return h.size() >= s.size() && h.compare(h.size() - s.size(), s.size(), s) == 0;
    };
    if (ends("total_deg") && c_total < 0) c_total = idx;
    else if (ends("heading_deg") && c_heading < 0) c_heading = idx;
    else if (ends("inclination_deg") && c_incl < 0) c_incl = idx;
  }
  if (inclination_only && c_trial >= 0 && c_incl >= 0 && c_total < 0 && c_heading < 0) {
    c_total = c_incl;  // read, then replaced by NaN below
    c_heading = c_incl;
  } else if (inclination_only) {
    return false;  // no such column: the table goes without it
  }
  if (c_trial < 0 || c_total < 0 || c_heading < 0 || c_incl < 0) {
    error = path + ": expected columns trial and " + prefix + "*total_deg, " + prefix +
            "*heading_deg, " + prefix + "*inclination_deg";
    return false;
  }
  std::size_t lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty()) continue;
    const auto f = split(line);
    const auto at = [&](int c) { return f[static_cast<std::size_t>(c)]; };
    marg_host::SampleError e{kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
    const int need = std::max({c_trial, c_total, c_heading, c_incl});
    if (static_cast<int>(f.size()) <= need || !to_number(at(c_total), e.total) ||
        !to_number(at(c_heading), e.heading) || !to_number(at(c_incl), e.inclination)) {
      error = path + ":" + std::to_string(lineno) + ": malformed row";
      return false;
    }
    if (inclination_only) e.total = e.heading = kNaN;
    ref.by_trial[at(c_trial)] = e;
  }
  return true;
}

// ---- markdown helpers ----------------------------------------------------------------------

using Metric = double marg_host::SampleError::*;

struct Column {
  std::string label;
  std::map<std::string, marg_host::SampleError> by_trial;
};

double mean_of(const Column& c, const std::vector<std::string>& trials, Metric m) {
  double s = 0;
  std::size_t n = 0;
  for (const auto& t : trials) {
    const auto it = c.by_trial.find(t);
    if (it == c.by_trial.end()) return kNaN;  // a mean over fewer trials would mislead
    s += it->second.*m;
    ++n;
  }
  return n ? s / static_cast<double>(n) : kNaN;
}

double value_of(const Column& c, const std::string& t, Metric m) {
  const auto it = c.by_trial.find(t);
  return it == c.by_trial.end() ? kNaN : it->second.*m;
}

// One row of cells; the smallest finite value is bold (lower is better).
std::string md_row(const std::string& head, const std::vector<double>& v) {
  double best = std::numeric_limits<double>::infinity();
  for (double x : v)
    if (std::isfinite(x)) best = std::min(best, std::round(x * 100) / 100);
  std::string s = "| " + head;
  for (double x : v) {
    if (!std::isfinite(x)) s += " | –";
    else if (std::round(x * 100) / 100 == best) s += " | **" + fmt(x, 2) + "**";
    else s += " | " + fmt(x, 2);
  }
  return s + " |\n";
}

void md_header(std::ostream& out, const std::string& first, const std::vector<Column>& cols) {
  out << "| " << first;
  for (const auto& c : cols) out << " | " << c.label;
  out << " |\n|---";
  for (std::size_t i = 0; i < cols.size(); ++i) out << "|---:";
  out << "|\n";
}

}  // namespace

void print_table(std::ostream& out, const BatchResult& r, const std::vector<std::string>& filters) {
  std::size_t tw = std::string("mean over N trials").size();
  for (const auto& t : r.trials) tw = std::max(tw, t.size());
  std::size_t fw = 6;
  for (const auto& f : filters) fw = std::max(fw, f.size());
  char buf[512];
  out << "RMSE in degrees over the counted samples (finite truth, movement = 1); "
         "total/heading/inclination: BROAD's metric; roll/pitch/yaw: ZYX Euler differences\n";
  std::snprintf(buf, sizeof buf, "%-*s  %-*s %8s %8s %8s %8s %8s %8s %8s\n", static_cast<int>(tw),
                "trial", static_cast<int>(fw), "filter", "samples", "total", "heading", "incl.",
                "roll", "pitch", "yaw");
  out << buf;
  const auto line = [&](const std::string& trial, const std::string& filter, const std::string& n,
                        const marg_host::SampleError& e, const std::string& note) {
    std::snprintf(buf, sizeof buf, "%-*s  %-*s %8s %8s %8s %8s %8s %8s %8s%s\n",
                  static_cast<int>(tw), trial.c_str(), static_cast<int>(fw), filter.c_str(),
                  n.c_str(), fmt(e.total, 3).c_str(), fmt(e.heading, 3).c_str(),
                  fmt(e.inclination, 3).c_str(), fmt(e.roll, 3).c_str(), fmt(e.pitch, 3).c_str(),
                  fmt(e.yaw, 3).c_str(), note.c_str());
    out << buf;
  };
  for (std::size_t t = 0; t < r.trials.size(); ++t) {
    for (std::size_t f = 0; f < filters.size(); ++f) {
      const Score& s = r.scores[t][f];
      const std::string note =
          s.n_missing() ? "  (" + std::to_string(s.n_missing()) + " counted samples without an estimate)" : "";
      line(f == 0 ? r.trials[t] : "", filters[f], std::to_string(s.n_scored), s.rms, note);
    }
  }
  if (r.trials.size() > 1) {
    const auto mean = mean_over_trials(r, filters.size());
    const std::string label = "mean over " + std::to_string(r.trials.size()) + " trials";
    for (std::size_t f = 0; f < filters.size(); ++f)
      line(f == 0 ? label : "", filters[f], "", mean[f], "");
  }
}

void print_csv(std::ostream& out, const BatchResult& r, const std::vector<std::string>& filters) {
  out << "trial,filter,total_deg,heading_deg,inclination_deg,roll_deg,pitch_deg,yaw_deg\n";
  const auto row = [&](const std::string& trial, const std::string& filter,
                       const marg_host::SampleError& e) {
    out << trial << ',' << filter << ',' << fmt(e.total, 4) << ',' << fmt(e.heading, 4) << ','
        << fmt(e.inclination, 4) << ',' << fmt(e.roll, 4) << ',' << fmt(e.pitch, 4) << ','
        << fmt(e.yaw, 4) << '\n';
  };
  for (std::size_t t = 0; t < r.trials.size(); ++t)
    for (std::size_t f = 0; f < filters.size(); ++f) row(r.trials[t], filters[f], r.scores[t][f].rms);
  const auto mean = mean_over_trials(r, filters.size());
  for (std::size_t f = 0; f < filters.size(); ++f) row("mean", filters[f], mean[f]);
}

bool read_results_csv(const std::string& path, std::vector<ResultRow>& rows, std::string& error) {
  rows.clear();
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot open";
    return false;
  }
  std::string line;
  std::size_t lineno = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    const auto f = split(line);
    if (!header) {
      if (f.size() != 8 || f[0] != "trial" || f[1] != "filter" || f[2] != "total_deg") {
        error = path + ":" + std::to_string(lineno) + ": not a marg-eval --csv header";
        return false;
      }
      header = true;
      continue;
    }
    ResultRow r;
    if (f.size() != 8 || !to_number(f[2], r.e.total) || !to_number(f[3], r.e.heading) ||
        !to_number(f[4], r.e.inclination) || !to_number(f[5], r.e.roll) ||
        !to_number(f[6], r.e.pitch) || !to_number(f[7], r.e.yaw)) {
      error = path + ":" + std::to_string(lineno) + ": malformed row";
      return false;
    }
    if (f[0] == "mean") continue;
    r.trial = f[0];
    r.filter = f[1];
    rows.push_back(r);
  }
  if (rows.empty()) {
    error = path + ": no result rows";
    return false;
  }
  return true;
}

bool format_markdown(const std::vector<ResultRow>& rows, const std::string& reference_dir,
                     std::ostream& out, std::string& error) {
  std::vector<std::string> trials, filters;
  std::map<std::string, Column> ours;
  for (const auto& r : rows) {
    if (std::find(trials.begin(), trials.end(), r.trial) == trials.end()) trials.push_back(r.trial);
    if (std::find(filters.begin(), filters.end(), r.filter) == filters.end()) filters.push_back(r.filter);
    ours[r.filter].label = "`" + r.filter + "`";
    ours[r.filter].by_trial[r.trial] = r.e;
  }
  std::vector<Column> cols;
  for (const auto& f : filters) cols.push_back(ours[f]);
  const std::size_t n_ours = cols.size();

  Reference madgwick, vqf, vqf6d;
  bool have_madgwick = false, have_vqf6d = false;
  if (!reference_dir.empty()) {
    error.clear();
    have_madgwick = read_reference(reference_dir + "/reference_madgwick_mahony.csv", "madgwick",
                                   "Madgwick (published)", madgwick, error);
    if (!error.empty()) return false;
    if (have_madgwick) cols.push_back(Column{madgwick.label, madgwick.by_trial});
    if (read_reference(reference_dir + "/reference_vqf.csv", "vqf9d", "VQF (published)", vqf, error))
      cols.push_back(Column{vqf.label, vqf.by_trial});
    if (!error.empty()) return false;
    have_vqf6d = read_reference(reference_dir + "/reference_vqf.csv", "vqf6d", "VQF 6D (published)", vqf6d,
                                error, true);
    if (!error.empty()) return false;
  }

  const struct {
    const char* title;
    Metric m;
  } metrics[] = {{"Total", &marg_host::SampleError::total},
                 {"Heading", &marg_host::SampleError::heading},
                 {"Inclination", &marg_host::SampleError::inclination}};
  for (const auto& mt : metrics) {
    out << "### " << mt.title << " RMSE per trial (°)\n\n";
    md_header(out, "trial", cols);
    for (const auto& t : trials) {
      std::vector<double> v;
      for (const auto& c : cols) v.push_back(value_of(c, t, mt.m));
      out << md_row(t, v);
    }
    std::vector<double> v;
    for (const auto& c : cols) v.push_back(mean_of(c, trials, mt.m));
    out << md_row("**mean of " + std::to_string(trials.size()) + "**", v) << "\n";
  }

  // Per group (groups.hpp), against VQF where its values are there.
  const Column* vqf_col = nullptr;
  for (const auto& c : cols)
    if (c.label == vqf.label && !vqf.label.empty()) vqf_col = &c;
  const auto agof_it = ours.find("agof");
  const bool gap_col = vqf_col != nullptr && agof_it != ours.end();
  const auto groups = group_trials(trials);
  out << "### Per group: plain mean of the per-trial total RMSE (°)\n\n";
  md_header(out, "group (trials)", cols);
  for (const auto& g : groups) {
    std::string head = g.name + " (";
    if (dataset_of(g.trials.front()) == Dataset::Broad) {
      for (std::size_t i = 0; i < g.trials.size(); ++i) head += (i ? " " : "") + g.trials[i].substr(0, 2);
    } else {
      head += std::to_string(g.trials.size());
    }
    head += ")";
    std::vector<double> v;
    for (const auto& c : cols) v.push_back(mean_of(c, g.trials, &marg_host::SampleError::total));
    out << md_row(head, v);
  }
  {
    std::vector<double> v;
    for (const auto& c : cols) v.push_back(mean_of(c, trials, &marg_host::SampleError::total));
    out << md_row("**all " + std::to_string(trials.size()) + "**", v) << "\n";
  }
  if (gap_col) {
    double worst = -std::numeric_limits<double>::infinity();
    std::string worst_group;
    for (const auto& g : groups) {
      const double d = mean_of(agof_it->second, g.trials, &marg_host::SampleError::total) -
                       mean_of(*vqf_col, g.trials, &marg_host::SampleError::total);
      if (d > worst) {
        worst = d;
        worst_group = g.name;
      }
    }
    out << "Largest group gap of `agof` behind VQF: " << (worst >= 0 ? "+" : "") << fmt(worst, 2) << "° ("
        << worst_group << ").\n\n";
  }
  if (vqf_col != nullptr) {
    out << "### Against VQF, trial by trial (total RMSE)\n\n"
        << "| filter | mean − VQF mean (°) | trials better than VQF | trials worse than VQF by > 3° |\n"
        << "|---|---:|---:|---|\n";
    for (std::size_t i = 0; i < n_ours; ++i) {
      std::size_t better = 0;
      std::string worse;
      std::size_t n_worse = 0;
      for (const auto& t : trials) {
        const double a = value_of(cols[i], t, &marg_host::SampleError::total);
        const double b = value_of(*vqf_col, t, &marg_host::SampleError::total);
        if (!std::isfinite(a) || !std::isfinite(b)) continue;
        if (a < b) ++better;
        if (a > b + 3.0) {
          ++n_worse;
          // named for our AGOF filters only (the baselines' lists would swamp the table)
          if (filters[i].rfind("agof", 0) == 0)
            worse += (worse.empty() ? "" : ", ") + t + " (" + fmt(a, 1) + " vs " + fmt(b, 1) + ")";
        }
      }
      out << "| " << cols[i].label << " | "
          << fmt(mean_of(cols[i], trials, &marg_host::SampleError::total) -
                     mean_of(*vqf_col, trials, &marg_host::SampleError::total), 2)
          << " | " << better << " of " << trials.size() << " | " << n_worse << (worse.empty() ? "" : ": " + worse)
          << " |\n";
    }
    out << "\n";
  }
  const auto imu_it = ours.find("agof-imu");
  if (imu_it != ours.end() && have_vqf6d) {
    std::vector<Column> icols = {imu_it->second, Column{vqf6d.label, vqf6d.by_trial}};
    if (agof_it != ours.end()) icols.push_back(agof_it->second);
    if (vqf_col != nullptr) icols.push_back(*vqf_col);
    out << "### IMU only (no magnetometer): inclination RMSE per trial (°)\n\n";
    md_header(out, "trial", icols);
    for (const auto& t : trials) {
      std::vector<double> v;
      for (const auto& c : icols) v.push_back(value_of(c, t, &marg_host::SampleError::inclination));
      out << md_row(t, v);
    }
    std::vector<double> v;
    for (const auto& c : icols) v.push_back(mean_of(c, trials, &marg_host::SampleError::inclination));
    out << md_row("**mean of " + std::to_string(trials.size()) + "**", v) << "\n";
  }

  std::vector<std::string> undisturbed, disturbed;
  for (const auto& t : trials) (is_disturbed(t) ? disturbed : undisturbed).push_back(t);
  const auto range = [](const std::vector<std::string>& g) {
    if (g.empty() || dataset_of(g.front()) != Dataset::Broad) return std::string();
    return g.front().substr(0, 2) + "–" + g.back().substr(0, 2) + " ";
  };
  out << "### Groups: plain mean of the per-trial RMSE (°)\n\n"
      << "| filter | total, undisturbed " << range(undisturbed) << "(" << undisturbed.size()
      << ") | total, disturbed " << range(disturbed) << "(" << disturbed.size() << ") | total, all ("
      << trials.size() << ") | heading, all | inclination, all |\n|---|---:|---:|---:|---:|---:|\n";
  for (const auto& c : cols) {
    out << "| " << c.label;
    const auto cell = [&](const std::vector<std::string>& g, Metric m) {
      out << " | " << (g.empty() ? std::string("–") : fmt(mean_of(c, g, m), 2));
    };
    cell(undisturbed, &marg_host::SampleError::total);
    cell(disturbed, &marg_host::SampleError::total);
    cell(trials, &marg_host::SampleError::total);
    cell(trials, &marg_host::SampleError::heading);
    cell(trials, &marg_host::SampleError::inclination);
    out << " |\n";
  }
  out << "\n### RMS roll / pitch / yaw error, mean over the trials (°, as in the paper's Table I)\n\n"
      << "| filter | roll | pitch | yaw |\n|---|---:|---:|---:|\n";
  for (std::size_t i = 0; i < n_ours; ++i)
    out << "| " << cols[i].label << " | " << fmt(mean_of(cols[i], trials, &marg_host::SampleError::roll), 2)
        << " | " << fmt(mean_of(cols[i], trials, &marg_host::SampleError::pitch), 2) << " | "
        << fmt(mean_of(cols[i], trials, &marg_host::SampleError::yaw), 2) << " |\n";

  const bool all_tyrex = std::all_of(trials.begin(), trials.end(),
                                     [](const std::string& t) { return dataset_of(t) == Dataset::Tyrex; });
  const auto gx = ours.find("gda-xio");
  if (!all_tyrex) out << "\n### Check: `gda-xio` reproduces the published Madgwick values\n\n";
  if (all_tyrex) {
    // TYREX publishes no per-trial Madgwick values to check against
  } else if (gx == ours.end()) {
    out << "Not checked: `gda-xio` is not in these results (not registered in marg-eval yet).\n";
  } else if (!have_madgwick) {
    out << "Not checked: reference_madgwick_mahony.csv not found in the BROAD folder.\n";
  } else {
    double max_diff = 0;
    std::string worst;
    std::size_t compared = 0;
    for (const auto& t : trials) {
      const auto it = madgwick.by_trial.find(t);
      const auto ot = gx->second.by_trial.find(t);
      if (it == madgwick.by_trial.end() || ot == gx->second.by_trial.end()) continue;
      ++compared;
      for (const auto& mt : metrics) {
        const double d = std::fabs(ot->second.*mt.m - it->second.*mt.m);
        if (!(d <= max_diff)) {
          max_diff = d;
          worst = t + " (" + mt.title + ")";
        }
      }
    }
    const bool pass = compared > 0 && max_diff <= 0.01;
    out << (pass ? "**PASS**" : "**FAIL**") << ": over " << compared
        << " trials, the largest |`gda-xio` − Madgwick| of total, heading and inclination RMSE is "
        << fmt(max_diff, 4) << "° (" << (worst.empty() ? "–" : worst)
        << "); the tolerance is 0.01°.\n";
  }

  out << "\n### Filter settings used\n\n";
  for (const auto& f : filters) {
    std::string err;
    const auto cfg = make_filter_config(f, err);
    if (!cfg) {
      out << "- `" << f << "`: not a registered filter (estimate file or older results)\n";
      continue;
    }
    out << "- `" << f << "`: " << cfg->description() << ". `" << cfg->settings_string() << "`\n";
  }
  error.clear();
  return true;
}

}  // namespace marg_eval
