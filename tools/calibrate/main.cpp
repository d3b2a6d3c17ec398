// marg-calibrate: computes a calibration from a recording with the node's own fitting code.
//   marg-calibrate --recording FILE [--out CAL.json] [--imu-mount MAP] [--mag-mount MAP]
//                  [--min-coverage F] [--min-cap-share F]
// Prints the report; writes the JSON (docs/calibration.md). Exit status: 0 when the
// magnetometer fit was accepted, 3 when it was refused (the file is still written, with the
// reason), 1 on a data error, 2 on a usage error.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "marg_calibrate/calfile.hpp"
#include "marg_calibrate/calibrate.hpp"

namespace {

int usage() {
  std::fprintf(stderr,
               "usage: marg-calibrate --recording FILE [--out CAL.json] [--imu-mount MAP] [--mag-mount MAP]\n"
               "                      [--min-coverage F] [--min-cap-share F]\n"
               "  computes what the recording allows: the magnetometer hard/soft iron always, the gyro\n"
               "  bias from still windows (3 s), the accelerometer offset/scale where six faces were held\n"
               "  MAP: chip axes to board axes, e.g. -y,+x,+z (board x = -chip y)\n"
               "  --min-coverage F   share of the 80 direction bins the fit needs (default 0.75)\n"
               "  --min-cap-share F  share of each +-x/y/z 45-deg cap it needs (default 0.5; 0: no check)\n"
               "  exit status: 0 magnetometer accepted, 3 refused (reason in the report and the file),\n"
               "               1 data error, 2 usage error\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string recording, out;
  marg_calibrate::Options opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& dst) {
      if (i + 1 >= argc) return false;
      dst = argv[++i];
      return true;
    };
    std::string v;
    if (a == "--recording") {
      if (!value(recording)) return usage();
    } else if (a == "--out") {
      if (!value(out)) return usage();
    } else if (a == "--imu-mount" || a == "--mag-mount") {
      if (!value(v)) return usage();
      if (!calib::Mounting::from_axis_map(v.c_str(), a == "--imu-mount" ? &opt.imu_mount : &opt.mag_mount)) {
        std::fprintf(stderr, "marg-calibrate: %s '%s': an axis map like -y,+x,+z (a proper rotation)\n",
                     a.c_str(), v.c_str());
        return 2;
      }
    } else if (a == "--min-coverage") {
      if (!value(v)) return usage();
      char* end = nullptr;
      const double c = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(c > 0.0 && c <= 1.0)) return usage();
      opt.mag.min_coverage = static_cast<float>(c);
    } else if (a == "--min-cap-share") {
      if (!value(v)) return usage();
      char* end = nullptr;
      const double c = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(c >= 0.0 && c <= 1.0)) return usage();
      opt.mag.min_cap_share = static_cast<float>(c);
    } else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else {
      std::fprintf(stderr, "marg-calibrate: unknown argument '%s'\n", a.c_str());
      return usage();
    }
  }
  if (recording.empty()) return usage();
  marg_host::Recording rec;
  marg_host::ReadError err;
  if (!marg_host::load_recording(recording, rec, err)) {
    std::fprintf(stderr, "marg-calibrate: %s\n", err.str().c_str());
    return 1;
  }
  const marg_calibrate::Report r = marg_calibrate::calibrate(rec, opt);
  std::fputs(marg_calibrate::text_report(r).c_str(), stdout);
  if (!out.empty()) {
    std::ofstream f(out);
    f << marg_calibrate::to_json(r);
    f.close();
    if (!f) {
      std::fprintf(stderr, "marg-calibrate: cannot write '%s'\n", out.c_str());
      return 1;
    }
    std::printf("\nwritten: %s\n", out.c_str());
  }
  return r.mag.ok() ? 0 : 3;
}
