// Scoring, filter runs and the parallel batch, see evaluate.hpp.
#include "marg_eval/evaluate.hpp"

#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <mutex>
#include <system_error>
#include <thread>

#include "marg_eval/plot.hpp"

namespace marg_eval {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

bool prepare_trial(marg_host::Recording rec, Trial& out, std::string& error) {
  out = Trial{};
  if (!rec.has_truth) {
    error = rec.path + ": the recording has no truth columns (quat_w..quat_z): nothing to score against";
    return false;
  }
  const std::size_t n = rec.rows.size();
  out.samples.reserve(n);
  out.truth.reserve(n);
  out.counted.reserve(n);
  marg_host::SampleConverter conv;
  for (std::size_t i = 0; i < n; ++i) {
    out.samples.push_back(conv.convert(rec.rows[i]));
    out.truth.push_back(marg_host::truth_nwu(rec, i));
    const bool c = marg_host::counts(rec, i);
    out.counted.push_back(c ? 1 : 0);
    out.n_counted += c ? 1 : 0;
  }
  if (out.n_counted == 0) {
    error = rec.path + ": no sample counts (truth missing everywhere or movement = 0 throughout)";
    return false;
  }
  if (n >= 2) {
    std::vector<double> dt(n - 1);
    for (std::size_t i = 1; i < n; ++i) dt[i - 1] = rec.rows[i].t_s - rec.rows[i - 1].t_s;
    std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
    out.period_s = dt[dt.size() / 2];
  }
  out.rec = std::move(rec);
  return true;
}

bool load_trial(const std::string& path, Trial& out, std::string& error, const RecordingTransform& transform) {
  marg_host::Recording rec;
  marg_host::ReadError err;
  if (!marg_host::load_recording(path, rec, err)) {
    error = err.str();
    return false;
  }
  if (transform) transform(rec);
  return prepare_trial(std::move(rec), out, error);
}

Score score_estimates(const Trial& trial, const Estimates& est) {
  marg_host::ErrorAccumulator acc;
  Score s;
  s.n_counted = trial.n_counted;
  const std::size_t n = std::min(est.size(), trial.truth.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!trial.counted[i] || !est[i].allFinite()) continue;
    acc.add(marg_host::sample_error(est[i], trial.truth[i]));
  }
  s.n_scored = acc.count();
  s.rms = acc.rms();
  return s;
}

Estimates run_filter(const Trial& trial, const FilterConfig& filter) {
  Estimates est(trial.samples.size(), marg_host::Quatd::Constant(kNaN));
  const auto run = filter.make();
  run->reset();
  for (std::size_t i = 0; i < trial.samples.size(); ++i) {
    // The status is in the filter's own counters; here only the orientation matters.
    (void)run->update(trial.samples[i]);
    if (run->initialised()) est[i] = run->orientation().cast<double>();
  }
  return est;
}

TrialTrace start_trace(const Trial& trial, std::size_t max_points) {
  TrialTrace tr;
  tr.trial = trial.rec.name;
  tr.truth.label = "truth";
  const std::size_t n = trial.samples.size();
  const std::size_t stride = std::max<std::size_t>(1, (n + max_points - 1) / std::max<std::size_t>(1, max_points));
  tr.stride = stride;
  for (std::size_t i = 0; i < n; i += stride) {
    tr.t.push_back(trial.rec.rows[i].t_s);
    const auto& q = trial.truth[i];
    if (q.allFinite()) {
      const auto e = marg::euler_zyx<double>(q.normalized());
      tr.truth.roll.push_back(static_cast<float>(e.roll * kDeg));
      tr.truth.pitch.push_back(static_cast<float>(e.pitch * kDeg));
      tr.truth.yaw.push_back(static_cast<float>(e.yaw * kDeg));
    } else {
      tr.truth.roll.push_back(NAN);
      tr.truth.pitch.push_back(NAN);
      tr.truth.yaw.push_back(NAN);
    }
    tr.truth.total.push_back(0.0f);
  }
  return tr;
}

void add_to_trace(TrialTrace& trace, const Trial& trial, const std::string& label,
                  const Estimates& est) {
  TraceSeries s;
  s.label = label;
  const std::size_t n = trial.samples.size();
  const std::size_t points = trace.t.size();
  for (std::size_t k = 0; k < points; ++k) {
    const std::size_t j = k * trace.stride;
    const marg_host::Quatd q = j < est.size() ? est[j] : marg_host::Quatd::Constant(kNaN);
    if (!q.allFinite()) {
      s.roll.push_back(NAN);
      s.pitch.push_back(NAN);
      s.yaw.push_back(NAN);
      s.total.push_back(NAN);
      continue;
    }
    const auto e = marg::euler_zyx<double>(q.normalized());
    s.roll.push_back(static_cast<float>(e.roll * kDeg));
    s.pitch.push_back(static_cast<float>(e.pitch * kDeg));
    s.yaw.push_back(static_cast<float>(e.yaw * kDeg));
    // The error is the RMS over the samples this point stands for, so a short spike between
    // two points still shows (and a picked sample does not stand for its whole window).
    double sum_sq = 0;
    std::size_t n_err = 0;
    for (std::size_t i = j; i < std::min(j + trace.stride, std::min(n, est.size())); ++i) {
      if (!trial.truth[i].allFinite() || !est[i].allFinite()) continue;
      const double t = marg_host::sample_error(est[i], trial.truth[i]).total;
      sum_sq += t * t;
      ++n_err;
    }
    s.total.push_back(n_err ? static_cast<float>(std::sqrt(sum_sq / static_cast<double>(n_err))) : NAN);
  }
  trace.estimates.push_back(std::move(s));
}

bool write_estimates(const std::string& path, const Trial& trial, const Estimates& est,
                     std::string& error) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    error = path + ": cannot write";
    return false;
  }
  std::fputs("t,qw,qx,qy,qz\n", f);
  for (std::size_t i = 0; i < est.size() && i < trial.rec.rows.size(); ++i) {
    if (!est[i].allFinite()) continue;
    std::fprintf(f, "%.6f,%.9f,%.9f,%.9f,%.9f\n", trial.rec.rows[i].t_s, est[i][0], est[i][1],
                 est[i][2], est[i][3]);
  }
  if (std::fclose(f) != 0) {
    error = path + ": write failed";
    return false;
  }
  return true;
}

bool looks_like_recording(const std::string& path) {
  gzFile gz = gzopen(path.c_str(), "rb");
  if (gz == nullptr) return false;
  char buf[4096];
  std::string header;
  while (gzgets(gz, buf, sizeof buf) != nullptr) {
    std::string l(buf);
    while (!l.empty() && (l.back() == '\n' || l.back() == '\r' || l.back() == ' ')) l.pop_back();
    if (l.empty() || l[0] == '#') continue;
    header = l;
    break;
  }
  gzclose(gz);
  bool t = false, g = false, a = false, m = false;
  std::size_t start = 0;
  for (;;) {
    const auto c = header.find(',', start);
    std::string name = header.substr(start, c == std::string::npos ? std::string::npos : c - start);
    const auto br = name.find('[');
    if (br != std::string::npos) name.resize(br);
    while (!name.empty() && name.back() == ' ') name.pop_back();
    while (!name.empty() && name.front() == ' ') name.erase(name.begin());
    t |= name == "t";
    g |= name == "gyr_x";
    a |= name == "acc_x";
    m |= name == "mag_x";
    if (c == std::string::npos) break;
    start = c + 1;
  }
  return t && g && a && m;
}

bool expand_inputs(const std::vector<std::string>& args, std::vector<std::string>& files,
                   std::vector<std::string>& notes, std::string& error) {
  namespace fs = std::filesystem;
  for (const auto& a : args) {
    std::error_code ec;
    if (fs::is_directory(a, ec)) {
      std::vector<std::string> found, left_out;
      for (const auto& de : fs::directory_iterator(a, ec)) {
        const std::string name = de.path().filename().string();
        if (de.is_directory(ec) || !(ends_with(name, ".csv") || ends_with(name, ".csv.gz"))) continue;
        if (looks_like_recording(de.path().string())) found.push_back(de.path().string());
        else left_out.push_back(name);
      }
      if (ec) {
        error = a + ": cannot list the folder: " + ec.message();
        return false;
      }
      if (found.empty()) {
        error = a + ": folder has no *.csv or *.csv.gz recordings";
        return false;
      }
      std::sort(found.begin(), found.end());
      if (!left_out.empty()) {
        std::sort(left_out.begin(), left_out.end());
        std::string n = a + ": left out, not recordings (no t, gyr_x, acc_x, mag_x columns):";
        for (const auto& l : left_out) n += " " + l;
        notes.push_back(n);
      }
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::exists(a, ec)) {
      files.push_back(a);
    } else {
      error = a + ": no such file or folder";
      return false;
    }
  }
  if (files.empty()) {
    error = "no recordings given";
    return false;
  }
  return true;
}

bool run_batch(const BatchOptions& opt, BatchResult& out, std::string& error) {
  const std::size_t n = opt.files.size();
  out = BatchResult{};
  out.trials.assign(n, std::string());
  out.scores.assign(n, std::vector<Score>(opt.filters.size()));
  std::vector<std::string> errors(n);
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  std::size_t done = 0;

  const auto work = [&] {
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= n) return;
      Trial trial;
      std::string err;
      bool ok = load_trial(opt.files[i], trial, err, opt.transform);
      if (ok) {
        out.trials[i] = trial.rec.name;
        TrialTrace trace;
        const bool plot = !opt.plot_dir.empty();
        if (plot) trace = start_trace(trial);
        for (std::size_t f = 0; f < opt.filters.size() && ok; ++f) {
          const Estimates est = run_filter(trial, *opt.filters[f]);
          out.scores[i][f] = score_estimates(trial, est);
          if (plot) add_to_trace(trace, trial, opt.filters[f]->name(), est);
          if (!opt.estimate_dir.empty()) {
            const std::string p = opt.estimate_dir + "/" + trial.rec.name + "." +
                                  opt.filters[f]->name() + ".csv";
            ok = write_estimates(p, trial, est, err);
          }
        }
        if (ok && plot) ok = plot_trace(opt.plot_dir, trace, err);
      }
      std::lock_guard<std::mutex> lock(mu);
      if (!ok) errors[i] = err;
      ++done;
      if (opt.on_trial_done) opt.on_trial_done(done, n, ok ? out.trials[i] : opt.files[i]);
    }
  };

  unsigned jobs = opt.jobs != 0 ? opt.jobs : std::max(1u, std::thread::hardware_concurrency());
  jobs = static_cast<unsigned>(std::min<std::size_t>(jobs, n));
  std::vector<std::thread> pool;
  for (unsigned j = 1; j < jobs; ++j) pool.emplace_back(work);
  work();  // this thread is a worker too
  for (auto& t : pool) t.join();

  error.clear();
  for (const auto& e : errors)
    if (!e.empty()) error += (error.empty() ? "" : "\n") + e;
  return error.empty();
}

std::vector<marg_host::SampleError> mean_over_trials(const BatchResult& r, std::size_t n_filters) {
  std::vector<marg_host::SampleError> mean(n_filters);
  if (r.scores.empty()) {
    for (auto& m : mean) m = marg_host::SampleError{kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
    return mean;
  }
  for (std::size_t f = 0; f < n_filters; ++f) {
    marg_host::SampleError s;
    for (const auto& row : r.scores) {
      const auto& e = row[f].rms;
      s.total += e.total;
      s.heading += e.heading;
      s.inclination += e.inclination;
      s.roll += e.roll;
      s.pitch += e.pitch;
      s.yaw += e.yaw;
    }
    const double k = static_cast<double>(r.scores.size());
    mean[f] = marg_host::SampleError{s.total / k, s.heading / k, s.inclination / k,
                                     s.roll / k, s.pitch / k, s.yaw / k};
  }
  return mean;
}

}  // namespace marg_eval
