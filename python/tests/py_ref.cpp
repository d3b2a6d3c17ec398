// The C++ side of the Python tests and benchmark, through marg-eval's own code path.
//   marg-py-ref est FILTER RECORDING OUT.f64   marg_eval::run_filter's estimates (N×4 doubles,
//                                              NaN before initialisation), raw little-endian,
//                                              then score_estimates' 6 RMS values + n_scored
//   marg-py-ref bench FILTER RECORDING REPS    samples/s of the C++ loop over the prepared
//                                              samples (the core's update and the quaternion
//                                              stored), best of REPS passes
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "marg_eval/evaluate.hpp"
#include "marg_eval/filters.hpp"

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: marg-py-ref est|bench FILTER RECORDING OUT.f64|REPS\n");
    return 2;
  }
  const std::string mode = argv[1];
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
      const auto t0 = std::chrono::steady_clock::now();
      for (std::size_t i = 0; i < trial.samples.size(); ++i) {
        (void)run->update(trial.samples[i]);
        const auto& q = run->orientation();
        for (int k = 0; k < 4; ++k) out[4 * i + k] = q[k];
      }
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      best = std::max(best, static_cast<double>(trial.samples.size()) / s);
    }
    std::printf("%.0f\n", best);
    return out.empty() ? 1 : 0;
  }
  std::fprintf(stderr, "unknown mode '%s'\n", mode.c_str());
  return 2;
}
