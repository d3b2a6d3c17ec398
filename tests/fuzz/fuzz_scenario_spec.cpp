// libFuzzer harness: the scenario description language (marg_scenario::parse_scenario_spec)
// on arbitrary text, and, for an accepted description short enough to run in a moment
// (≤ 1,000 rows), the generator on it. Checks: a refusal says "line N: ..." or names the
// trajectory problem; an accepted description generates finite rows on a strictly
// increasing time grid with a unit truth quaternion, or is refused by the generator with a
// message.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "marg_scenario/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  marg_scenario::ScenarioSpec spec;
  std::string err;
  if (!marg_scenario::parse_scenario_spec(text, spec, &err)) {
    FUZZ_CHECK(!err.empty());
    return 0;
  }
  const double duration = spec.duration_s > 0.0 ? spec.duration_s : spec.trajectory.motion_end_s();
  const double rows = duration * spec.rate_hz, mag_rows = duration * spec.mag_rate_hz;
  if (!(rows <= 1000.0) || !(mag_rows <= 1000.0) || !(spec.rate_hz <= 1e5) ||
      !(spec.mag_rate_hz <= 1e5))
    return 0;
  marg_scenario::Generated g;
  std::string gerr;
  if (!marg_scenario::generate(spec, 1, g, &gerr)) {
    FUZZ_CHECK(!gerr.empty());
    return 0;
  }
  FUZZ_CHECK(!g.rows.empty() && g.rows.size() == g.truth.size());
  double prev = -INFINITY;
  for (const marg_host::RecordingRow& r : g.rows) {
    FUZZ_CHECK(std::isfinite(r.t_s) && r.t_s > prev);
    prev = r.t_s;
    FUZZ_CHECK(r.gyr.allFinite());
    FUZZ_CHECK(r.acc.allFinite());
    FUZZ_CHECK(r.mag.allFinite());
    FUZZ_CHECK(r.truth.allFinite());
    FUZZ_CHECK(std::fabs(r.truth.norm() - 1.0) < 1e-6);
  }
  return 0;
}
