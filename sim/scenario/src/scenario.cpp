// The generator: trajectory + magnetic environment + sensor channels → recording rows.
#include "marg_scenario/scenario.hpp"

#include <cmath>

namespace marg_scenario {
namespace {

bool fail(std::string* error, const std::string& msg) {
  if (error != nullptr) *error = msg;
  return false;
}

}  // namespace

bool generate(const ScenarioSpec& spec, std::uint64_t seed, Generated& out, std::string* error) {
  out = Generated{};
  if (!(spec.rate_hz > 0.0) || !std::isfinite(spec.rate_hz)) return fail(error, "rate must be > 0");
  if (!(spec.mag_rate_hz > 0.0) || !std::isfinite(spec.mag_rate_hz))
    return fail(error, "mag_rate must be > 0");
  Trajectory traj = spec.trajectory;
  std::string terr;
  if (!traj.finalise(&terr)) return fail(error, terr);
  const double duration = spec.duration_s > 0.0 ? spec.duration_s : traj.motion_end_s();
  if (!(duration > 0.0)) return fail(error, "duration is zero (no motion segments and no duration)");

  // Time grids on whole microseconds: exact in the file (%.6f) and in the cores' µs stamps.
  SensorSuite suite = spec.sensors ? *spec.sensors
                                   : make_sensor_suite(spec.errors, spec.rate_hz, spec.mag_rate_hz, seed);
  if (!spec.sensors) {
    if (spec.gyro_bias) suite.gyro.bias = *spec.gyro_bias;
    if (spec.hard_iron) suite.mag.hard_iron = *spec.hard_iron;
    if (spec.soft_iron) suite.mag.soft_iron = *spec.soft_iron;
    if (spec.acc_bias) suite.acc.bias = *spec.acc_bias;
    if (spec.acc_scale)
      for (int i = 0; i < 3; ++i) suite.acc.scale_misalignment(i, i) = (*spec.acc_scale)[i];
  }
  if (!(suite.gyro.odr_hz > 0.0) || !(suite.mag.odr_hz > 0.0))
    return fail(error, "sensor ODRs must be > 0");
  const std::int64_t dt_us = std::llround(1e6 / suite.gyro.odr_hz);
  const std::int64_t mag_dt_us = std::llround(1e6 / suite.mag.odr_hz);
  if (dt_us <= 0 || mag_dt_us <= 0) return fail(error, "rate too high for a 1 µs grid");
  const std::int64_t n_rows = static_cast<std::int64_t>(std::floor(duration * 1e6 / static_cast<double>(dt_us) + 1e-9)) + 1;

  MagneticEnvironment env = spec.magnetic;
  for (DipoleEpisode& e : env.magnets) e.ref = traj.evaluate(e.t_on_s).p;

  SensorChannel gyro(suite.gyro, derive_seed(seed, stream::kGyro));
  SensorChannel acc(suite.acc, derive_seed(seed, stream::kAcc));
  SensorChannel mag(suite.mag, derive_seed(seed, stream::kMag));
  const Vec3d up(0.0, 0.0, 1.0);

  out.rows.reserve(static_cast<std::size_t>(n_rows));
  out.truth.reserve(static_cast<std::size_t>(n_rows));
  Vec3d mag_held = Vec3d::Zero();
  std::int64_t next_mag = 0;  // index of the next magnetometer sample
  std::int64_t prev_us = 0;
  for (std::int64_t k = 0; k < n_rows; ++k) {
    const std::int64_t t_us = k * dt_us;
    const double t = static_cast<double>(t_us) * 1e-6;
    RowTruth tr;
    tr.kin = traj.evaluate(t);
    tr.gyr = k == 0 ? tr.kin.omega : traj.step_rate(static_cast<double>(prev_us) * 1e-6, t);
    tr.acc = marg::rotate_to_sensor(tr.kin.q, Vec3d(spec.gravity_m_s2 * up + tr.kin.a_lin));
    tr.field_earth_uT = env.field_uT(t, tr.kin.p);
    tr.mag = marg::rotate_to_sensor(tr.kin.q, tr.field_earth_uT);

    // Magnetometer conversions completed in (t_{k−1}, t_k] (k = 0: the one at 0); each one
    // advances the channel, the last is what the register holds at t_k.
    bool fresh = false;
    while (next_mag * mag_dt_us <= t_us) {
      const double tm = static_cast<double>(next_mag * mag_dt_us) * 1e-6;
      Vec3d b_s;
      if (next_mag * mag_dt_us == t_us) {
        b_s = tr.mag;
      } else {
        const Kinematics km = traj.evaluate(tm);
        b_s = marg::rotate_to_sensor(km.q, env.field_uT(tm, km.p));
      }
      mag_held = mag.measure(b_s);
      fresh = true;
      ++next_mag;
    }

    marg_host::RecordingRow row;
    row.t_s = t;
    row.gyr = gyro.measure(tr.gyr);
    row.acc = acc.measure(tr.acc);
    row.mag = mag_held;
    row.truth = tr.kin.q;
    row.movement = true;
    row.mag_new = fresh ? 1 : 0;
    out.rows.push_back(row);
    out.truth.push_back(tr);
    prev_us = t_us;
  }
  out.sensors = suite;
  return true;
}

bool write_recording(const Generated& g, const std::string& path, std::string* error) {
  marg_host::RecordingWriter w;
  if (!w.open(path, /*with_truth=*/true, /*with_mag_new=*/true))
    return fail(error, "cannot open " + path + " for writing");
  for (const marg_host::RecordingRow& r : g.rows)
    if (!w.write(r)) return fail(error, "write error on " + path);
  if (!w.close()) return fail(error, "error closing " + path);
  return true;
}

}  // namespace marg_scenario
