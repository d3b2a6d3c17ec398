// The scenario description language and the named scenarios (scenario.hpp).
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "marg_scenario/scenario.hpp"

namespace marg_scenario {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Parser {
  std::vector<std::string> tok;
  std::size_t line = 0;
  std::string err;

  bool fail(const std::string& m) {
    err = "line " + std::to_string(line) + ": " + m;
    return false;
  }
  bool num(std::size_t i, double& v) {
    if (i >= tok.size()) return fail("'" + tok[0] + "': missing argument " + std::to_string(i));
    const char* s = tok[i].c_str();
    char* end = nullptr;
    errno = 0;
    v = std::strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !std::isfinite(v))
      return fail("'" + tok[0] + "': argument " + std::to_string(i) + " is not a number: '" + tok[i] + "'");
    return true;
  }
  bool vec(std::size_t i, Vec3d& v) { return num(i, v[0]) && num(i + 1, v[1]) && num(i + 2, v[2]); }
  bool count(std::size_t lo, std::size_t hi) {
    const std::size_t n = tok.size() - 1;
    if (n < lo || n > hi)
      return fail("'" + tok[0] + "' takes " + (lo == hi ? std::to_string(lo) : std::to_string(lo) + ".." + std::to_string(hi)) +
                  " arguments, found " + std::to_string(n));
    return true;
  }
  // x | y | z with an optional sign, or "ax,ay,az".
  bool axis(std::size_t i, Vec3d& v) {
    if (i >= tok.size()) return fail("'" + tok[0] + "': missing axis");
    std::string s = tok[i];
    double sign = 1.0;
    if (!s.empty() && (s[0] == '-' || s[0] == '+') && s.size() == 2) {
      sign = s[0] == '-' ? -1.0 : 1.0;
      s = s.substr(1);
    }
    if (s == "x") v = Vec3d::UnitX() * sign;
    else if (s == "y") v = Vec3d::UnitY() * sign;
    else if (s == "z") v = Vec3d::UnitZ() * sign;
    else {
      std::stringstream ss(tok[i]);
      std::string part;
      int n = 0;
      while (std::getline(ss, part, ',')) {
        char* end = nullptr;
        const double d = std::strtod(part.c_str(), &end);
        if (n >= 3 || end == part.c_str() || *end != '\0') return fail("bad axis '" + tok[i] + "' (x, -y, or ax,ay,az)");
        v[n++] = d;
      }
      if (n != 3) return fail("bad axis '" + tok[i] + "' (x, -y, or ax,ay,az)");
    }
    if (!(v.norm() > 0.0)) return fail("zero axis");
    return true;
  }
};

bool statement(Parser& p, const std::string& raw_line, ScenarioSpec& s) {
  const std::string& k = p.tok[0];
  Trajectory& tr = s.trajectory;
  double a = 0, b = 0, c = 0, d = 0;
  Vec3d v, w;
  if (k == "name") {
    if (!p.count(1, 1)) return false;
    s.name = p.tok[1];
  } else if (k == "description") {
    const auto pos = raw_line.find("description");
    std::string rest = raw_line.substr(pos + 11);
    const auto first = rest.find_first_not_of(" \t");
    const auto last = rest.find_last_not_of(" \t\r");
    s.description = first == std::string::npos ? "" : rest.substr(first, last - first + 1);
  } else if (k == "rate") {
    if (!p.count(1, 1) || !p.num(1, a)) return false;
    if (!(a > 0.0)) return p.fail("rate must be > 0");
    s.rate_hz = a;
  } else if (k == "mag_rate") {
    if (!p.count(1, 1) || !p.num(1, a)) return false;
    if (!(a > 0.0)) return p.fail("mag_rate must be > 0");
    s.mag_rate_hz = a;
  } else if (k == "duration") {
    if (!p.count(1, 1) || !p.num(1, a)) return false;
    if (!(a > 0.0)) return p.fail("duration must be > 0");
    s.duration_s = a;
  } else if (k == "gravity") {
    if (!p.count(1, 1) || !p.num(1, a)) return false;
    s.gravity_m_s2 = a;
  } else if (k == "errors") {
    if (!p.count(1, 1)) return false;
    if (!parse_error_preset(p.tok[1].c_str(), s.errors)) return p.fail("errors: off, calibrated or raw");
  } else if (k == "earth_field") {
    if (!p.count(2, 2) || !p.num(1, a) || !p.num(2, b)) return false;
    s.magnetic.earth_uT = earth_field_nwu(a, b * kDeg);
  } else if (k == "start") {
    if (!p.count(3, 3) || !p.vec(1, v)) return false;
    tr.q0 = marg::quat_from_euler_zyx<double>(v[0] * kDeg, v[1] * kDeg, v[2] * kDeg);
  } else if (k == "position") {
    if (!p.count(3, 3) || !p.vec(1, v)) return false;
    tr.p0 = v;
  } else if (k == "hold") {
    if (!p.count(1, 1) || !p.num(1, a)) return false;
    if (!(a >= 0.0)) return p.fail("duration must be >= 0");
    tr.segments.push_back(RotationSegment::hold(a));
  } else if (k == "spin") {
    if (!p.count(4, 4) || !p.num(1, a) || !p.vec(2, v)) return false;
    if (!(a >= 0.0)) return p.fail("duration must be >= 0");
    tr.segments.push_back(RotationSegment::spin(a, v * kDeg));
  } else if (k == "turn") {
    if (!p.count(3, 3) || !p.num(1, a) || !p.axis(2, v) || !p.num(3, b)) return false;
    if (!(a > 0.0)) return p.fail("a turn needs a duration > 0");
    tr.segments.push_back(RotationSegment::turn(a, v, b * kDeg));
  } else if (k == "swing") {
    if (p.tok.size() < 7 || (p.tok.size() - 4) % 3 != 0 || p.tok.size() > 13)
      return p.fail("swing DURATION FREQ RAMP then 1..3 × (AXIS AMP_DEG PHASE_DEG)");
    if (!p.num(1, a) || !p.num(2, b) || !p.num(3, c)) return false;
    if (!(a > 0.0) || !(b >= 0.0) || !(c >= 0.0)) return p.fail("swing: duration > 0, freq and ramp >= 0");
    std::vector<SwingAxis> axes;
    for (std::size_t i = 4; i < p.tok.size(); i += 3) {
      SwingAxis sa;
      if (!p.axis(i, sa.axis) || !p.num(i + 1, d) || !p.num(i + 2, w[0])) return false;
      sa.amplitude_rad = d * kDeg;
      sa.phase_rad = w[0] * kDeg;
      axes.push_back(sa);
    }
    tr.segments.push_back(RotationSegment::swing_about(a, b, c, axes));
  } else if (k == "pulse") {
    if (!p.count(5, 5) || !p.num(1, a) || !p.num(2, b) || !p.vec(3, v)) return false;
    if (!(b > 0.0)) return p.fail("pulse duration must be > 0");
    tr.translation.push_back(TranslationTerm::pulse(a, b, v));
  } else if (k == "oscillate") {
    if (!p.count(6, 7) || !p.num(1, a) || !p.num(2, b) || !p.num(3, c) || !p.vec(4, v)) return false;
    d = 0.0;
    if (p.tok.size() == 8 && !p.num(7, d)) return false;
    if (!(b > a) || !(c > 0.0)) return p.fail("oscillate: T1 > T0 and FREQ > 0");
    tr.translation.push_back(TranslationTerm::oscillate(a, b, c, v, d * kDeg));
  } else if (k == "walk") {
    if (!p.count(6, 6) || !p.num(1, a) || !p.num(2, b) || !p.num(3, c) || !p.vec(4, v)) return false;
    if (!(b > a) || !(c >= 0.0)) return p.fail("walk: T1 > T0 and RAMP >= 0");
    tr.translation.push_back(TranslationTerm::walk(a, b, c, v));
  } else if (k == "lever") {
    if (!p.count(3, 3) || !p.vec(1, v)) return false;
    tr.has_lever = true;
    tr.lever_body = v;
  } else if (k == "magnet") {
    if (!p.count(7, 11)) return false;
    DipoleEpisode e;
    if (!p.num(1, e.t_on_s) || !p.num(2, e.t_off_s) || !p.num(3, e.dist_m) || !p.vec(4, e.dir) ||
        !p.num(7, e.moment_Am2))
      return false;
    if (p.tok.size() > 8 && !p.num(8, e.sway_m)) return false;
    if (p.tok.size() > 9 && !p.num(9, e.sway_hz)) return false;
    if (p.tok.size() > 10 && !p.num(10, a)) return false;
    if (p.tok.size() > 10) e.tilt_rad = a * kDeg;
    if (p.tok.size() > 11 && !p.num(11, e.approach_s)) return false;
    if (!(e.t_off_s > e.t_on_s) || !(e.dist_m > 0.0) || !(e.dir.norm() > 0.0))
      return p.fail("magnet: T_OFF > T_ON, DIST > 0, non-zero direction");
    s.magnetic.magnets.push_back(e);
  } else if (k == "steel") {
    if (!(p.tok.size() == 5 || p.tok.size() == 6 || p.tok.size() == 9))
      return p.fail("steel X Y Z RADIUS [MU_R [REM_X REM_Y REM_Z]]");
    SteelObject st;
    if (!p.vec(1, st.pos) || !p.num(4, st.radius_m)) return false;
    if (p.tok.size() >= 6 && !p.num(5, st.mu_r)) return false;
    if (p.tok.size() == 9 && !p.vec(6, st.remanent_Am2)) return false;
    if (!(st.radius_m > 0.0) || !(st.mu_r >= 1.0)) return p.fail("steel: RADIUS > 0, MU_R >= 1");
    s.magnetic.steel.push_back(st);
  } else if (k == "gyro_bias") {
    if (!p.count(3, 3) || !p.vec(1, v)) return false;
    s.gyro_bias = Vec3d(v * kDeg);
  } else if (k == "hard_iron") {
    if (!p.count(3, 3) || !p.vec(1, v)) return false;
    s.hard_iron = v;
  } else if (k == "acc_bias") {
    if (!p.count(3, 3) || !p.vec(1, v)) return false;
    s.acc_bias = v;
  } else if (k == "acc_scale") {
    if (!p.count(3, 3) || !p.vec(1, v)) return false;
    if (!(v.minCoeff() > 0.5 && v.maxCoeff() < 2.0)) return p.fail("acc_scale: each in (0.5, 2)");
    s.acc_scale = v;
  } else if (k == "soft_iron") {
    if (!p.count(9, 9)) return false;
    Mat3d m;
    for (int i = 0; i < 9; ++i)
      if (!p.num(static_cast<std::size_t>(i + 1), m(i / 3, i % 3))) return false;
    s.soft_iron = m;
  } else {
    return p.fail("unknown keyword '" + k + "' (see marg-scenario --help-spec)");
  }
  return true;
}

}  // namespace

const char* const kSpecHelp =
    "Scenario description: one statement per line, '#' starts a comment. Units: s, deg, deg/s,\n"
    "m, m/s, m/s^2, uT, A*m^2. Earth frame NWU (x north, y west, z up); body = sensor frame.\n"
    "  name NAME | description TEXT\n"
    "  rate HZ               gyro/accelerometer ODR = row rate (default 208)\n"
    "  mag_rate HZ           magnetometer ODR (default 80; held between updates, mag_new column)\n"
    "  duration S            total length (default: end of the rotation segments)\n"
    "  errors off|calibrated|raw   sensor error preset (default calibrated)\n"
    "  gravity M_S2 | earth_field INTENSITY_UT DIP_DEG (default 48 uT, 64 deg down)\n"
    "  start ROLL PITCH YAW  initial orientation, ZYX Euler, deg\n"
    "  position X Y Z        initial sensor (or pivot) position, m\n"
    "Rotation segments, one after the other:\n"
    "  hold S\n"
    "  spin S WX WY WZ       constant body rate, deg/s\n"
    "  turn S AXIS ANGLE     about a body axis (x, -y, or ax,ay,az), minimum-jerk profile\n"
    "  swing S FREQ RAMP AXIS AMP PHASE [AXIS AMP PHASE [AXIS AMP PHASE]]\n"
    "                        oscillation about up to 3 successive body axes, envelope ramp RAMP s\n"
    "Translation (earth frame; terms add up):\n"
    "  pulse T0 DURATION AX AY AZ         full-sine acceleration pulse, peak m/s^2\n"
    "  oscillate T0 T1 FREQ AX AY AZ [PHASE]  sinusoidal acceleration, m/s^2\n"
    "  walk T0 T1 RAMP VX VY VZ           velocity m/s with raised-cosine ramps\n"
    "  lever RX RY RZ                     sensor offset from a pivot, body frame, m\n"
    "Magnetic disturbances:\n"
    "  magnet T_ON T_OFF DIST DX DY DZ MOMENT [SWAY_M SWAY_HZ TILT_DEG APPROACH_S]\n"
    "                        a dipole brought to DIST m from the sensor along (DX,DY,DZ), swayed\n"
    "                        sideways and rocked, taken away at T_OFF (defaults 0.05 0.8 29 1)\n"
    "  steel X Y Z RADIUS [MU_R [REMX REMY REMZ]]  fixed steel, sphere magnetised by the earth field\n"
    "Overrides of the preset's draws:\n"
    "  gyro_bias X Y Z (deg/s) | hard_iron X Y Z (uT) | soft_iron M11 M12 ... M33\n"
    "  acc_bias X Y Z (m/s^2) | acc_scale SX SY SZ (1 = exact)\n";

bool parse_scenario_spec(const std::string& text, ScenarioSpec& out, std::string* error) {
  Parser p;
  std::stringstream in(text);
  std::string raw;
  while (std::getline(in, raw)) {
    ++p.line;
    std::string line = raw;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::stringstream ls(line);
    p.tok.clear();
    std::string t;
    while (ls >> t) p.tok.push_back(t);
    if (p.tok.empty()) continue;
    if (!statement(p, line, out)) {
      if (error != nullptr) *error = p.err;
      return false;
    }
  }
  std::string terr;
  if (!out.trajectory.finalise(&terr)) {
    if (error != nullptr) *error = terr;
    return false;
  }
  return true;
}

const std::vector<NamedScenario>& named_scenarios() {
  static const std::vector<NamedScenario> list = {
      {"static", "Test I without disturbance: at rest, slightly tilted, 60 s",
       "description Test I without magnetic disturbance: the sensor lies still for 60 s\n"
       "start 4 -3 30\n"
       "hold 60\n"},
      {"static-md",
       "Test I: at rest, a magnet (0.3 A*m^2) swayed 12-15 cm from the sensor, three times",
       "description Test I: at rest while a magnet is swayed near the sensor intermittently\n"
       "start 4 -3 30\n"
       "hold 60\n"
       "# magnet T_ON T_OFF DIST  DIR(earth)     MOMENT SWAY_M SWAY_HZ TILT APPROACH\n"
       "magnet   8   20   0.12   0.6 0.8 0.2     0.3    0.05   0.8     30   1.5\n"
       "magnet  28   38   0.14  -0.7 0.3 0.4     0.3    0.04   1.1     40   1.5\n"
       "magnet  45   55   0.15   0.2 -0.9 -0.3   0.3    0.06   0.6     25   1.5\n"},
      {"slow-rpy", "Test II: slow single-axis roll (45 deg), pitch (40 deg) and yaw (90 deg) and back",
       "description Test II: slow single-axis roll, pitch and yaw movements, peak rates 17-34 deg/s\n"
       "start 0 0 20\n"
       "hold 3\n"
       "turn 4 x 45\n"
       "hold 2\n"
       "turn 4 x -45\n"
       "hold 3\n"
       "turn 4 y 40\n"
       "hold 2\n"
       "turn 4 y -40\n"
       "hold 3\n"
       "turn 5 z 90\n"
       "hold 2\n"
       "turn 5 z -90\n"
       "hold 3\n"},
      {"fast", "Test III: sudden fast movements, linear acceleration up to 2.4 g, rates up to 8 rad/s",
       "description Test III: sudden fast movements with large linear acceleration\n"
       "start 2 -2 -40\n"
       "hold 5\n"
       "turn 0.5 z 60          # 5.0-5.5 s, peak 225 deg/s\n"
       "hold 3\n"
       "turn 0.4 x -50         # 8.5-8.9 s\n"
       "hold 0.6\n"
       "turn 0.4 x 50          # 9.5-9.9 s\n"
       "hold 3\n"
       "swing 2 3 0.3 y 25 0 x 10 90   # 12.9-14.9 s, shaken at 3 Hz, peak ~470 deg/s\n"
       "hold 3\n"
       "turn 0.5 z -60         # 17.9-18.4 s\n"
       "hold 6.6\n"
       "pulse 5.0 0.5   22 8 0\n"
       "pulse 8.5 0.4   -5 18 6\n"
       "pulse 9.5 0.4    5 -18 -6\n"
       "oscillate 12.9 14.9 3   12 0 6\n"
       "pulse 17.9 0.5  -20 -6 4\n"},
      {"arm-swing",
       "Arm swing (walking in place): +-25 deg at 0.9 Hz, wrist 0.6 m below the shoulder, gait bounce",
       "description Human arm swing: shoulder pendulum with roll/yaw components, wrist sensor on a 0.6 m lever\n"
       "start 0 0 10\n"
       "hold 3\n"
       "swing 24 0.9 2  y 25 0  x 6 90  z 4 45\n"
       "hold 3\n"
       "lever 0 0 -0.6\n"
       "oscillate 3 27 1.8  0 0 1.5\n"},
      {"calibration",
       "Calibration motion: still 4 s, six faces held 3 s each, then a 48 s tumble through every direction",
       "description The guided calibration: gyro still period, six faces (accelerometer), full-sphere tumble (magnetometer)\n"
       "start 0 0 0\n"
       "hold 4                 # still: gyro bias\n"
       "hold 3\n"
       "turn 2 x 90\n"
       "hold 3\n"
       "turn 2 x 90\n"
       "hold 3\n"
       "turn 2 x 90\n"
       "hold 3\n"
       "turn 2 x 90\n"
       "turn 2 y 90\n"
       "hold 3\n"
       "turn 3 y 180\n"
       "hold 3\n"
       "turn 2 y 90\n"
       "# tumble: full turns about x, stepping the x axis 30 deg about y each time, then the same\n"
       "# about z stepping about x: the field sweeps cones at every angle (the sphere of directions)\n"
       "turn 3 x 360\n" "turn 1 y 30\n"
       "turn 3 x 360\n" "turn 1 y 30\n"
       "turn 3 x 360\n" "turn 1 y 30\n"
       "turn 3 x 360\n" "turn 1 y 30\n"
       "turn 3 x 360\n" "turn 1 y 30\n"
       "turn 3 x 360\n" "turn 1 y 30\n"
       "turn 3 z 360\n" "turn 1 x 30\n"
       "turn 3 z 360\n" "turn 1 x 30\n"
       "turn 3 z 360\n" "turn 1 x 30\n"
       "turn 3 z 360\n" "turn 1 x 30\n"
       "turn 3 z 360\n" "turn 1 x 30\n"
       "turn 3 z 360\n" "turn 1 x 30\n"
       "hold 2\n"},
      {"walk-steel",
       "Walking at 1.2 m/s with a swinging arm past a steel cabinet 0.45 m beside the path",
       "description Gait past fixed steel (an induced dipole): field magnitude and direction change for ~2 s\n"
       "start 0 0 0\n"
       "position -12 0 1.4\n"
       "hold 2\n"
       "swing 20 0.9 2  y 20 0  x 5 90\n"
       "hold 2\n"
       "lever 0 0 -0.6\n"
       "walk 2 22 1.5  1.2 0 0\n"
       "oscillate 2 22 1.8  0 0 1.2\n"
       "steel 0 0.45 0.8 0.25\n"},
  };
  return list;
}

bool make_named_scenario(const std::string& name, ScenarioSpec& out, std::string* error) {
  for (const NamedScenario& n : named_scenarios()) {
    if (name != n.name) continue;
    out = ScenarioSpec{};
    if (!parse_scenario_spec(n.spec, out, error)) return false;
    out.name = n.name;
    return true;
  }
  if (error != nullptr) *error = "unknown scenario '" + name + "' (see --list)";
  return false;
}

}  // namespace marg_scenario
