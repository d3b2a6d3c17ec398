// marg-scenario: writes a synthetic recording with exact truth (NWU) in the project's format,
// from a named scenario or a description file. Same seed → the same file, byte for byte.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include <filesystem>

#include "marg_body/limb_scenario.hpp"
#include "marg_scenario/scenario.hpp"

namespace {

int usage(int rc) {
  std::fprintf(rc == 0 ? stdout : stderr,
               "usage: marg-scenario --name NAME|--spec FILE --seed N --out FILE.csv[.gz]\n"
               "                     [--rate HZ] [--mag-rate HZ] [--duration S]\n"
               "                     [--noise on|off] [--errors off|calibrated|raw]\n"
               "       marg-scenario --list | --show NAME | --help-spec\n"
               "  --list       the named scenarios, one line each\n"
               "  --show NAME  print a named scenario's description (a starting point for --spec)\n"
               "  --noise off  ideal sensors (same as --errors off); sampling at the ODRs stays\n"
               "  The file has the truth quaternion (sensor -> NWU) and a mag_new column.\n"
               "  --name upper-limb-reach --out DIR: a body capture, one recording per node on\n"
               "               its own clock, with truth_joints.csv and body.json (docs/body.md);\n"
               "               --duration is the movement part, --errors off|calibrated,\n"
               "               --base-heading-error DEG turns the thorax sensor's heading axis,\n"
               "               --forearm-dipole M puts a 0.5 A m^2 magnet M metres from the forearm\n"
               "               sensor from the movement's start (a disturbed field there),\n"
               "               --calib-flexions N: N elbow flexions after the pose for the\n"
               "               functional calibration (body.json's elbow flexion_window),\n"
               "               --pose-axial-error DEG: the upper arm turned DEG about its long\n"
               "               axis while the pose is held (and the flexions)\n"
               "  --name gait-knee --out DIR: the same for pelvis/thigh/shank/foot walking on a\n"
               "               treadmill (hip, knee, ankle truth; --duration, --errors, and\n"
               "               --calib-flexions N: knee flexions, the knee's flexion_window)\n");
  return rc;
}

bool parse_number(const char* s, double& v) {
  char* end = nullptr;
  errno = 0;
  v = std::strtod(s, &end);
  return end != s && *end == '\0' && errno == 0;
}

bool parse_u64(const char* s, std::uint64_t& v) {
  char* end = nullptr;
  errno = 0;
  if (*s == '-') return false;
  v = std::strtoull(s, &end, 10);
  return end != s && *end == '\0' && errno == 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace marg_scenario;
  std::string name, spec_file, out;
  std::uint64_t seed = 0;
  bool have_seed = false;
  double rate = 0.0, mag_rate = 0.0, duration = 0.0, base_heading_error = 0.0, forearm_dipole = 0.0;
  double pose_axial_error = 0.0;
  int calib_flexions = 0;
  const char* errors = nullptr;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    const bool has_value = i + 1 < argc;
    if (!std::strcmp(a, "--help") || !std::strcmp(a, "-h")) return usage(0);
    if (!std::strcmp(a, "--list")) {
      for (const NamedScenario& n : named_scenarios()) std::printf("%-11s %s\n", n.name, n.summary);
      std::printf("%-11s %s\n", "upper-limb-reach",
                  "thorax/upper arm/forearm/hand reaching, 4 nodes with own clocks (--out DIR)");
      std::printf("%-11s %s\n", "gait-knee",
                  "pelvis/thigh/shank/foot walking on a treadmill, 4 nodes with own clocks (--out DIR)");
      return 0;
    }
    if (!std::strcmp(a, "--help-spec")) {
      std::fputs(kSpecHelp, stdout);
      return 0;
    }
    if (!std::strcmp(a, "--show") && has_value) {
      const std::string want = argv[++i];
      for (const NamedScenario& n : named_scenarios())
        if (want == n.name) {
          std::printf("# %s: %s\n%s", n.name, n.summary, n.spec);
          return 0;
        }
      std::fprintf(stderr, "marg-scenario: unknown scenario '%s' (see --list)\n", want.c_str());
      return 2;
    }
    if (!std::strcmp(a, "--name") && has_value) name = argv[++i];
    else if (!std::strcmp(a, "--spec") && has_value) spec_file = argv[++i];
    else if (!std::strcmp(a, "--out") && has_value) out = argv[++i];
    else if (!std::strcmp(a, "--seed") && has_value) {
      if (!parse_u64(argv[++i], seed)) return usage(2);
      have_seed = true;
    } else if (!std::strcmp(a, "--rate") && has_value) {
      if (!parse_number(argv[++i], rate) || !(rate > 0.0)) return usage(2);
    } else if (!std::strcmp(a, "--mag-rate") && has_value) {
      if (!parse_number(argv[++i], mag_rate) || !(mag_rate > 0.0)) return usage(2);
    } else if (!std::strcmp(a, "--duration") && has_value) {
      if (!parse_number(argv[++i], duration) || !(duration > 0.0)) return usage(2);
    } else if (!std::strcmp(a, "--noise") && has_value) {
      const char* v = argv[++i];
      if (!std::strcmp(v, "off")) errors = "off";
      else if (std::strcmp(v, "on") != 0) return usage(2);
    } else if (!std::strcmp(a, "--forearm-dipole") && has_value) {
      if (!parse_number(argv[++i], forearm_dipole) || !(forearm_dipole > 0.0)) return usage(2);
    } else if (!std::strcmp(a, "--calib-flexions") && has_value) {
      double n = 0.0;
      if (!parse_number(argv[++i], n) || n < 1.0 || n > 20.0 || n != std::floor(n)) {
        std::fprintf(stderr, "marg-scenario: --calib-flexions N takes a whole number 1..20\n");
        return 2;
      }
      calib_flexions = static_cast<int>(n);
    } else if (!std::strcmp(a, "--pose-axial-error") && has_value) {
      if (!parse_number(argv[++i], pose_axial_error) || std::fabs(pose_axial_error) > 45.0) {
        std::fprintf(stderr, "marg-scenario: --pose-axial-error DEG takes -45..45\n");
        return 2;
      }
    } else if (!std::strcmp(a, "--base-heading-error") && has_value) {
      if (!parse_number(argv[++i], base_heading_error)) return usage(2);
    } else if (!std::strcmp(a, "--errors") && has_value) {
      errors = argv[++i];
    } else {
      std::fprintf(stderr, "marg-scenario: unknown or incomplete option '%s'\n", a);
      return usage(2);
    }
  }
  if ((name.empty() == spec_file.empty()) || out.empty() || !have_seed) return usage(2);

  std::string err;
  if (name == "upper-limb-reach" || name == "gait-knee") {
    const bool gait = name == "gait-knee";
    if (gait && (pose_axial_error != 0.0 || forearm_dipole > 0.0 || base_heading_error != 0.0)) {
      std::fprintf(stderr, "marg-scenario: gait-knee takes none of --pose-axial-error, --forearm-dipole, "
                           "--base-heading-error\n");
      return 2;
    }
    marg_body::LimbScenarioOptions lo;
    lo.seed = seed;
    lo.base_heading_error_deg = base_heading_error;
    lo.forearm_dipole_m = forearm_dipole;
    lo.calib_flexions = calib_flexions;
    lo.pose_axial_deg = pose_axial_error;
    if (duration > 0.0) lo.motion_s = duration;
    if (rate > 0.0) lo.rate_hz = rate;
    if (mag_rate > 0.0) lo.mag_rate_hz = mag_rate;
    if (errors != nullptr) {
      if (!std::strcmp(errors, "off")) lo.sensor_errors = false;
      else if (std::strcmp(errors, "calibrated") != 0) {
        std::fprintf(stderr, "marg-scenario: %s takes --errors off or calibrated\n", name.c_str());
        return 2;
      }
    }
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec || !(gait ? marg_body::write_gait_knee(lo, out, err) : marg_body::write_upper_limb_reach(lo, out, err))) {
      std::fprintf(stderr, "marg-scenario: %s\n", ec ? ("cannot create " + out).c_str() : err.c_str());
      return 1;
    }
    std::fprintf(stderr, "marg-scenario: %s seed %llu: %.1f s, 4 nodes -> %s/\n", name.c_str(),
                 static_cast<unsigned long long>(seed), marg_body::limb_duration(lo), out.c_str());
    return 0;
  }
  ScenarioSpec spec;
  if (!name.empty()) {
    if (!make_named_scenario(name, spec, &err)) {
      std::fprintf(stderr, "marg-scenario: %s\n", err.c_str());
      return 2;
    }
  } else {
    std::ifstream f(spec_file);
    if (!f) {
      std::fprintf(stderr, "marg-scenario: cannot read %s\n", spec_file.c_str());
      return 1;
    }
    std::stringstream ss;
    ss << f.rdbuf();
    if (!parse_scenario_spec(ss.str(), spec, &err)) {
      std::fprintf(stderr, "marg-scenario: %s: %s\n", spec_file.c_str(), err.c_str());
      return 2;
    }
  }
  if (rate > 0.0) spec.rate_hz = rate;
  if (mag_rate > 0.0) spec.mag_rate_hz = mag_rate;
  if (duration > 0.0) spec.duration_s = duration;
  if (errors != nullptr && !parse_error_preset(errors, spec.errors)) {
    std::fprintf(stderr, "marg-scenario: --errors takes off, calibrated or raw\n");
    return 2;
  }

  Generated g;
  if (!generate(spec, seed, g, &err) || !write_recording(g, out, &err)) {
    std::fprintf(stderr, "marg-scenario: %s\n", err.c_str());
    return 1;
  }
  std::fprintf(stderr, "marg-scenario: %s seed %llu: %zu rows, %.3f s, errors %s -> %s\n",
               spec.name.empty() ? spec_file.c_str() : spec.name.c_str(),
               static_cast<unsigned long long>(seed), g.rows.size(), g.rows.back().t_s,
               to_string(spec.errors), out.c_str());
  return 0;
}
