// marg-body: recorded per-node files → aligned, calibrated segments → joint angles and an
// OpenSim orientation file (pipeline.hpp; docs/body.md).
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "marg_body/pipeline.hpp"
#include "marg_body/plots.hpp"

namespace {

int usage(int rc) {
  std::fprintf(rc == 0 ? stdout : stderr,
               "usage: marg-body --config BODY.json --out DIR [options] NODE_FILE...\n"
               "  NODE_FILE     node<ID>.csv[.gz]: one node's recording on its own clock, beside\n"
               "                node<ID>.sync.csv (node_us,host_s pairs) unless --clock trust\n"
               "  --rate HZ     output grid (default 100)\n"
               "  --max-gap S   no interpolation across a longer gap (default 0.1)\n"
               "  --clock sync|trust  sync: fit each node's clock to the host's from its sync\n"
               "                file (default); trust: the recordings' t is already host time\n"
               "  --still-gyro-dps X, --still-deg X  calibration stillness limits (5, 2)\n"
               "  --set KEY=VALUE  an AGOF setting (marg-eval --list)\n"
               "  --heading-correction  turn each hinge / 2-DoF joint's child about the vertical\n"
               "                so the joint constraint holds (no magnetometer at the joint)\n"
               "  --heading-window S  its window (default 4), --heading-min-sensitivity X (0.15)\n"
               "  --no-functional  ignore the config's flexion windows: the pose alone\n"
               "  --min-flexion DEG  flexion range a flexion window must show (default 30)\n"
               "  --plot DIR    one PNG per joint (its angles over time) into DIR, by gnuplot\n"
               "                (Debian: gnuplot-nox; MARG_GNUPLOT names another binary)\n"
               "writes DIR/joints.csv, DIR/orientations.sto, DIR/calibration.sto\n"
               "exit status: 0 done, 1 a data error, 2 a usage error, 3 the calibration refused\n");
  return rc;
}

bool number(const char* s, double& v) {
  char* end = nullptr;
  errno = 0;
  v = std::strtod(s, &end);
  return end != s && *end == '\0' && errno == 0 && std::isfinite(v);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace marg_body;
  std::string config, out, plot_dir;
  std::vector<std::string> files;
  PipelineOptions o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    if (a == "-h" || a == "--help") return usage(0);
    if (a == "--config" && has) config = argv[++i];
    else if (a == "--out" && has) out = argv[++i];
    else if (a == "--plot" && has) plot_dir = argv[++i];
    else if (a == "--rate" && has) {
      if (!number(argv[++i], o.rate_hz) || !(o.rate_hz > 0.0)) return usage(2);
    } else if (a == "--max-gap" && has) {
      if (!number(argv[++i], o.max_gap_s) || !(o.max_gap_s > 0.0)) return usage(2);
    } else if (a == "--still-gyro-dps" && has) {
      if (!number(argv[++i], o.still_gyro_dps) || !(o.still_gyro_dps > 0.0)) return usage(2);
    } else if (a == "--still-deg" && has) {
      if (!number(argv[++i], o.still_deg) || !(o.still_deg > 0.0)) return usage(2);
    } else if (a == "--clock" && has) {
      const std::string v = argv[++i];
      if (v == "sync") o.clock = ClockMode::Sync;
      else if (v == "trust") o.clock = ClockMode::Trust;
      else return usage(2);
    } else if (a == "--heading-correction") {
      o.heading_correction = true;
    } else if (a == "--heading-window" && has) {
      if (!number(argv[++i], o.heading.window_s) || !(o.heading.window_s > 0.0)) return usage(2);
    } else if (a == "--heading-min-sensitivity" && has) {
      if (!number(argv[++i], o.heading.min_sensitivity) || !(o.heading.min_sensitivity >= 0.0)) return usage(2);
    } else if (a == "--no-functional") {
      o.functional = false;
    } else if (a == "--min-flexion" && has) {
      if (!number(argv[++i], o.functional_opts.min_flexion_deg) || !(o.functional_opts.min_flexion_deg >= 0.0)) return usage(2);
    } else if (a == "--set" && has) {
      o.filter_sets.push_back(argv[++i]);
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "marg-body: unknown or incomplete option '%s'\n", a.c_str());
      return usage(2);
    } else {
      files.push_back(a);
    }
  }
  if (config.empty() || out.empty() || files.empty()) return usage(2);
  BodyConfig cfg;
  std::string err;
  if (!load_body_config(config, cfg, err)) {
    std::fprintf(stderr, "marg-body: %s\n", err.c_str());
    return 1;
  }
  PipelineResult r;
  if (!run_pipeline(cfg, files, o, r, err)) {
    std::fprintf(stderr, "marg-body: %s\n", err.c_str());
    return err.rfind("calibration:", 0) == 0 ? 3 : 1;
  }
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec || !write_outputs(cfg, r, out, err)) {
    std::fprintf(stderr, "marg-body: %s\n", ec ? ("cannot create " + out).c_str() : err.c_str());
    return 1;
  }
  if (!plot_dir.empty()) {
    std::vector<std::string> pngs;
    std::filesystem::create_directories(plot_dir, ec);
    if (ec || !plot_joints(cfg, out + "/joints.csv", plot_dir, pngs, err)) {
      std::fprintf(stderr, "marg-body: %s\n", ec ? ("cannot create " + plot_dir).c_str() : err.c_str());
      return 1;
    }
    for (const std::string& p : pngs) std::printf("plot: %s\n", p.c_str());
  }
  for (const NodeReport& n : r.nodes) {
    if (!n.present) {
      std::printf("node %d %-12s %s: no samples; its joints are left empty\n", n.node, n.segment.c_str(), n.file.c_str());
      continue;
    }
    double gap_s = 0.0;
    for (const Gap& g : n.gaps) gap_s += g.to_s - g.from_s;
    std::printf("node %d %-12s samples=%zu clock: drift=%+.2f ppm pairs=%zu latency above floor median=%.2f ms p95=%.2f ms"
                " | gaps=%zu (%.2f s), filter restarts=%zu, rows before init=%zu | pose: gyro dev %.2f dps, spread %.2f deg, mount %.1f deg\n",
                n.node, n.segment.c_str(), n.samples, n.fit.drift_ppm(), n.fit.pairs, n.fit.median_excess_ms,
                n.fit.p95_excess_ms, n.gaps.size(), gap_s, n.restarts, n.before_init, n.still_gyro_dps, n.still_deg, n.mount_deg);
    for (std::size_t g = 0; g < n.gaps.size() && g < 5; ++g)
      std::printf("  gap %.3f … %.3f s\n", n.gaps[g].from_s, n.gaps[g].to_s);
  }
  std::printf("heading in the pose: %.1f deg from north towards west\n", r.heading_deg);
  for (const FunctionalReport& f : r.functional) {
    if (!f.applied) {
      std::printf("functional %-10s not applied: %s (the pose's mounting kept)\n", f.joint.c_str(), f.reason.c_str());
      continue;
    }
    std::printf("functional %-10s samples=%zu residual=%.2f dps conditioning=%.3g flexion range=%.1f deg"
                " | axis parent (%.3f %.3f %.3f) child (%.3f %.3f %.3f) | mounting moved from the pose's by %.1f / %.1f deg\n",
                f.joint.c_str(), f.samples, f.residual_dps, f.conditioning, f.flexion_range_deg, f.axis_parent[0],
                f.axis_parent[1], f.axis_parent[2], f.axis_child[0], f.axis_child[1], f.axis_child[2],
                f.parent_change_deg, f.child_change_deg);
  }
  for (const HeadingReport& h : r.heading) {
    if (!h.applied) {
      std::printf("heading correction %-10s not applied: %s\n", h.joint.c_str(), h.reason.c_str());
      continue;
    }
    std::printf("heading correction %-10s rows=%zu accepted=%zu refused: too little motion=%zu ambiguous=%zu"
                " missing segment=%zu (refused rows keep the last accepted offset) | offset mean %.2f deg, max %.2f deg\n",
                h.joint.c_str(), h.rows, h.accepted, h.weak, h.ambiguous, h.sparse, h.mean_abs_deg, h.max_abs_deg);
  }
  std::printf("grid: %zu rows at %.1f Hz, %zu joint columns -> %s/joints.csv, orientations.sto, calibration.sto\n",
              r.grid_s.size(), o.rate_hz, r.columns.size(), out.c_str());
  std::printf("throughput: %zu node samples in %.3f s of compute (AGOF, alignment, resampling, joints; one thread): %.0f samples/s; reading %.3f s\n",
              r.samples_total, r.compute_s, r.compute_s > 0.0 ? static_cast<double>(r.samples_total) / r.compute_s : 0.0, r.read_s);
  return 0;
}
