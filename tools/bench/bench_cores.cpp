// ns per update of the filter cores (Google Benchmark). Run: build/release/tools/bench/marg-bench
// The input is a deterministic moving trajectory (rotating sensor in a fixed field), so the
// Gauss–Newton step is always exercised; no I/O in the timed loop.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "marg/agof.hpp"
#include "marg/gda.hpp"

namespace {

std::vector<marg::MargSample> make_samples(std::size_t n) {
  std::vector<marg::MargSample> out(n);
  const marg::Vec3 g(0.0f, 0.0f, 9.81f), b(20.0f, 0.0f, -40.0f);
  marg::Quat q = marg::quat_identity<float>();
  for (std::size_t i = 0; i < n; ++i) {
    const float t = static_cast<float>(i) * 0.01f;
    const marg::Vec3 w(0.8f * std::sin(0.7f * t), 0.6f * std::cos(0.5f * t), 0.9f * std::sin(0.3f * t));
    q = (q + 0.5f * marg::quat_mul<float>(q, marg::quat_pure<float>(w)) * 0.01f).normalized();
    out[i].t_us = static_cast<std::int64_t>(i) * 10000;
    out[i].gyr = w + marg::Vec3(0.01f, -0.02f, 0.005f);
    out[i].acc = marg::rotate_to_sensor<float>(q, g) + marg::Vec3(0.1f * std::sin(3.0f * t), 0.0f, 0.0f);
    out[i].mag = marg::rotate_to_sensor<float>(q, b);
  }
  return out;
}

template <typename Filter, typename Settings>
void run_filter(benchmark::State& state, const Settings& settings) {
  const auto samples = make_samples(4096);
  Filter f(settings);
  std::size_t i = 0;
  for (auto _ : state) {
    auto st = f.update(samples[i]);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(f.orientation());
    if (++i == samples.size()) {
      i = 0;
      f.reset();
    }
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
}

void run_agof(benchmark::State& state, const marg::AgofSettings& settings) {
  run_filter<marg::Agof>(state, settings);
}

void BM_AgofDefault(benchmark::State& s) { run_agof(s, marg::AgofSettings::product_default()); }
// The product default without the online hard-iron estimate (the fixed core's default): its cost.
void BM_AgofDefaultNoMagOffset(benchmark::State& s) { run_agof(s, marg::AgofSettings::product_default_fixed()); }
// The in-run baseline of tools/bench-cortexm: Madgwick's MARG filter as x-io's MadgwickAHRS.c.
void BM_GdaXio(benchmark::State& s) { run_filter<marg::Gda>(s, marg::GdaSettings::xio()); }
void BM_AgofPaper(benchmark::State& s) { run_agof(s, marg::AgofSettings::paper()); }
void BM_AgofAdaptiveWeights(benchmark::State& s) {
  auto st = marg::AgofSettings::paper();
  st.fusion = marg::FusionForm::AdaptiveWeights;
  run_agof(s, st);
}
BENCHMARK(BM_AgofDefault);
BENCHMARK(BM_AgofDefaultNoMagOffset);
BENCHMARK(BM_GdaXio);
BENCHMARK(BM_AgofPaper);
BENCHMARK(BM_AgofAdaptiveWeights);

}  // namespace

BENCHMARK_MAIN();
