// The C++ side of the Python tests and benchmark, through marg-eval's own code path.
//   marg-py-ref est FILTER RECORDING OUT.f64   marg_eval::run_filter's estimates (N×4 doubles,
//                                              NaN before initialisation), raw little-endian,
//                                              then score_estimates' 6 RMS values + n_scored
//   (bench modes: samples per CPU second of the thread)
//   marg-py-ref bench FILTER RECORDING REPS    samples/s of the C++ loop over the prepared
//                                              samples (the core's update and the quaternion
//                                              stored), best of REPS passes
//   marg-py-ref bench-batch FILTER RECORDING REPS  samples/s of the Python module's own batch
//                                              loop (python/src/batch.hpp: conversion from
//                                              arrays, update, quat/status/flags/bias written)
//                                              without the interpreter, best of REPS passes
//                                              (FILTER: agof, agof-fixed, gda, kf, fqa with
//                                              the Python classes' default settings)
#include <algorithm>
#include <ctime>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "batch.hpp"
#include "marg_eval/evaluate.hpp"
#include "marg_eval/filters.hpp"

namespace {

/// CPU seconds of this thread: on a shared machine the time the scheduler gives to other jobs
/// is not counted (bench.py times the Python side the same way).
double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// Best-of-reps samples/s of marg_py::run_batch over the recording's rows as numpy holds them.
template <typename Core>
double bench_batch(const marg_host::Recording& rec, const typename Core::Settings& settings, int reps) {
  const std::size_t n = rec.rows.size();
  std::vector<double> t(n), gyr(3 * n), acc(3 * n), mag(3 * n);
  std::vector<std::int8_t> mag_new(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& r = rec.rows[i];
    t[i] = r.t_s;
    for (int k = 0; k < 3; ++k) {
      gyr[3 * i + k] = r.gyr[k];
      acc[3 * i + k] = r.acc[k];
      mag[3 * i + k] = r.mag[k];
    }
    mag_new[i] = static_cast<std::int8_t>(r.mag_new);
  }
  const marg_py::BatchIn in{t.data(), gyr.data(), acc.data(), mag.data(), mag_new.data()};
  // Outputs allocated once, outside the clock (as the bench loop's): the C++ side at its best.
  std::vector<float> quat(4 * n), bias(3 * n);
  std::vector<std::uint8_t> status(n);
  std::vector<std::uint16_t> flags(n);
  const marg_py::BatchOut out{quat.data(), status.data(), flags.data(), Core::kHasBias ? bias.data() : nullptr};
  double best = 0.0;
  for (int r = 0; r < reps; ++r) {
    Core core(settings);
    marg_host::SampleConverter conv;
    const double t0 = cpu_s();
    marg_py::run_batch(core, conv, n, in, out);
    const double s = cpu_s() - t0;
    best = std::max(best, static_cast<double>(n) / s);
  }
  return best;
}

int run_bench_batch(const std::string& name, const std::string& path, int reps) {
  marg_host::Recording rec;
  marg_host::ReadError err;
  if (!marg_host::load_recording(path, rec, err)) {
    std::fprintf(stderr, "%s\n", err.str().c_str());
    return 1;
  }
  double v = 0.0;
  if (name == "agof") v = bench_batch<marg_py::AgofCore>(rec, marg::AgofSettings::product_default(), reps);
  else if (name == "agof-fixed") v = bench_batch<marg_py::AgofFixedCore>(rec, marg::AgofSettings::product_default_fixed(), reps);
  else if (name == "gda") v = bench_batch<marg_py::GdaCore>(rec, marg::GdaSettings::paper(), reps);
  else if (name == "kf") v = bench_batch<marg_py::KfCore>(rec, marg::KfSettings::typical_mems(), reps);
  else if (name == "fqa") v = bench_batch<marg_py::FqaCore>(rec, marg::FqaSettings::paper(), reps);
  else {
    std::fprintf(stderr, "bench-batch: unknown filter '%s' (agof, agof-fixed, gda, kf, fqa)\n", name.c_str());
    return 2;
  }
  std::printf("%.0f\n", v);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: marg-py-ref est|bench|bench-batch FILTER RECORDING OUT.f64|REPS\n");
    return 2;
  }
  const std::string mode = argv[1];
  if (mode == "bench-batch") return run_bench_batch(argv[2], argv[3], std::max(1, std::atoi(argv[4])));
  std::string err;
  const auto filter = marg_eval::make_filter_config(argv[2], err);
  if (!filter) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 2;
  }
  marg_eval::Trial trial;
  if (!marg_eval::load_trial(argv[3], trial, err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  if (mode == "est") {
    const marg_eval::Estimates est = marg_eval::run_filter(trial, *filter);
    const marg_eval::Score s = marg_eval::score_estimates(trial, est);
    std::FILE* f = std::fopen(argv[4], "wb");
    if (f == nullptr) {
      std::perror(argv[4]);
      return 1;
    }
    for (const auto& q : est) std::fwrite(q.data(), sizeof(double), 4, f);
    const double tail[7] = {s.rms.total, s.rms.heading, s.rms.inclination, s.rms.roll,
                            s.rms.pitch, s.rms.yaw, static_cast<double>(s.n_scored)};
    std::fwrite(tail, sizeof(double), 7, f);
    return std::fclose(f) == 0 ? 0 : 1;
  }
  if (mode == "bench") {
    const int reps = std::max(1, std::atoi(argv[4]));
    std::vector<float> out(trial.samples.size() * 4);
    double best = 0.0;
    for (int r = 0; r < reps; ++r) {
      const auto run = filter->make();
      run->reset();
      const double t0 = cpu_s();
      for (std::size_t i = 0; i < trial.samples.size(); ++i) {
        (void)run->update(trial.samples[i]);
        const auto& q = run->orientation();
        for (int k = 0; k < 4; ++k) out[4 * i + k] = q[k];
      }
      const double s = cpu_s() - t0;
      best = std::max(best, static_cast<double>(trial.samples.size()) / s);
    }
    std::printf("%.0f\n", best);
    return out.empty() ? 1 : 0;
  }
  std::fprintf(stderr, "unknown mode '%s'\n", mode.c_str());
  return 2;
}
