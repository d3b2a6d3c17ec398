// A scenario: a trajectory, a magnetic environment and sensor error models, turned into a
// recording in the project's format (docs/recording-format.md) with the exact truth.
//
// One row per gyro/accelerometer sample (both at `rate_hz`, time stamps on a whole-µs grid so
// they are exact in the file and for the cores). Per row k at t_k:
//   gyro  = rotation vector of q(t_{k−1})* ⊗ q(t_k) / Δt  — the true body rate when it is
//           constant over the step, and in every case the rate whose closed-form step turns the
//           previous truth into this one (so integrating the gyro gives back the truth);
//   acc   = R(q)ᵀ (g·up + a_lin)   specific force, +g up at rest;
//   mag   = R(q)ᵀ B(t, p)          B = earth field + dipoles, earth frame, sampled at the
//           magnetometer's own instants (its ODR) and held between them; mag_new = 1 on the
//           rows where a new value arrived;
//   quat  = q(t_k), sensor → NWU; movement = 1.
// Each sensor's errors are applied by its own SensorChannel with its own random stream.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "marg_host/recording.hpp"
#include "marg_scenario/magnetic.hpp"
#include "marg_scenario/sensor_model.hpp"
#include "marg_scenario/trajectory.hpp"

namespace marg_scenario {

struct ScenarioSpec {
  std::string name;
  std::string description;
  double rate_hz = 208.0;       ///< gyro/accelerometer ODR = row rate (LSM6DSOX ODR 208 Hz)
  double mag_rate_hz = 80.0;    ///< magnetometer ODR (LIS3MDL's highest regular ODR)
  double duration_s = 0.0;      ///< 0 = the end of the motion segments
  double gravity_m_s2 = 9.80665;
  ErrorPreset errors = ErrorPreset::Calibrated;
  Trajectory trajectory;
  MagneticEnvironment magnetic;

  // Overrides applied on top of the preset's draws (units: rad/s, µT).
  std::optional<Vec3d> gyro_bias;
  std::optional<Vec3d> hard_iron;
  std::optional<Mat3d> soft_iron;
  std::optional<Vec3d> acc_bias;   ///< m/s²
  std::optional<Vec3d> acc_scale;  ///< diagonal of T (1 = no scale error)
  /// When set, used exactly as given (rates included) instead of the preset: for tests.
  std::optional<SensorSuite> sensors;
};

/// What was true at a row (sensor frame for the vectors, before any sensor error).
struct RowTruth {
  Kinematics kin;
  Vec3d field_earth_uT = Vec3d::Zero();
  Vec3d gyr = Vec3d::Zero();  ///< the ideal gyro value of the row (step rate)
  Vec3d acc = Vec3d::Zero();  ///< specific force at t_k
  Vec3d mag = Vec3d::Zero();  ///< field at t_k (not held)
};

struct Generated {
  std::vector<marg_host::RecordingRow> rows;
  std::vector<RowTruth> truth;
  SensorSuite sensors;  ///< the suite used (with the unit's drawn errors)
};

/// Runs the scenario. Fails (with a message) on an invalid spec: non-positive rates, a
/// malformed trajectory, a duration of zero.
[[nodiscard]] bool generate(const ScenarioSpec& spec, std::uint64_t seed, Generated& out,
                            std::string* error = nullptr);

/// Writes the rows with RecordingWriter (truth in NWU, mag_new column; gzip for *.gz).
[[nodiscard]] bool write_recording(const Generated& g, const std::string& path,
                                   std::string* error = nullptr);

// ---- the description language and the named scenarios -----------------------------------

/// Parses a scenario description (one statement per line, '#' comments; the keywords are
/// listed in kSpecHelp). On error returns false with "line N: ..." in *error.
[[nodiscard]] bool parse_scenario_spec(const std::string& text, ScenarioSpec& out,
                                       std::string* error = nullptr);

/// Keyword reference of the description language (printed by marg-scenario --help-spec).
extern const char* const kSpecHelp;

struct NamedScenario {
  const char* name;
  const char* summary;  ///< one line
  const char* spec;     ///< description in the language above
};

[[nodiscard]] const std::vector<NamedScenario>& named_scenarios();
/// Looks the name up and parses its description.
[[nodiscard]] bool make_named_scenario(const std::string& name, ScenarioSpec& out,
                                       std::string* error = nullptr);

}  // namespace marg_scenario
