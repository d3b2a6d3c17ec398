// libFuzzer harness: the body configuration parser (marg_body::parse_body_config: JSON through
// nlohmann-json's SAX interface, then the body model's rules) on arbitrary text.
// Checks: a refusal names the file and a line of the text ("fuzz.json:N: reason", N no
// larger than the text's line count) and gives a reason; an accepted config has segments with unique names and
// node ids 0..255 that segment_of_node finds again, joints between two different existing
// segments with free angles the joint type has, a heading segment that exists and a unit
// axis, finite calibration times (still_s > 0), and parses to the same model twice.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>

#include "fuzz_check.hpp"
#include "marg_body/config.hpp"

namespace {

bool same(const marg_body::BodyConfig& a, const marg_body::BodyConfig& b) {
  if (a.name != b.name || a.segments.size() != b.segments.size() || a.joints.size() != b.joints.size() ||
      a.heading_segment != b.heading_segment || a.heading_axis != b.heading_axis || a.still_s != b.still_s ||
      a.calibration_start_s != b.calibration_start_s)
    return false;
  for (std::size_t i = 0; i < a.segments.size(); ++i)
    if (a.segments[i].name != b.segments[i].name || a.segments[i].node != b.segments[i].node ||
        a.segments[i].side != b.segments[i].side || a.segments[i].opensim_body != b.segments[i].opensim_body)
      return false;
  for (std::size_t i = 0; i < a.joints.size(); ++i)
    if (a.joints[i].name != b.joints[i].name || a.joints[i].type != b.joints[i].type ||
        a.joints[i].kind != b.joints[i].kind || a.joints[i].parent != b.joints[i].parent ||
        a.joints[i].child != b.joints[i].child || a.joints[i].angles != b.joints[i].angles)
      return false;
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  marg_body::BodyConfig cfg;
  std::string err;
  if (!marg_body::parse_body_config(text, "fuzz.json", cfg, err)) {
    // "fuzz.json:N: reason", N a line of the text (0 only for an empty text or a missing key
    // of the top-level object, which has no line of its own).
    FUZZ_CHECK(err.rfind("fuzz.json:", 0) == 0);
    const std::size_t colon = err.find(": ", 10);
    FUZZ_CHECK(colon != std::string::npos && colon > 10 && colon + 2 < err.size());
    std::size_t line = 0;
    for (std::size_t i = 10; i < colon; ++i) {
      FUZZ_CHECK(err[i] >= '0' && err[i] <= '9');
      line = line * 10 + static_cast<std::size_t>(err[i] - '0');
    }
    std::size_t lines = 1;
    for (const char c : text) lines += c == '\n' ? 1u : 0u;
    FUZZ_CHECK(line <= lines);
    return 0;
  }
  FUZZ_CHECK(!cfg.segments.empty());
  std::set<std::string> names;
  std::set<int> nodes;
  for (std::size_t i = 0; i < cfg.segments.size(); ++i) {
    const marg_body::SegmentConfig& s = cfg.segments[i];
    FUZZ_CHECK(!s.name.empty() && !s.opensim_body.empty());
    FUZZ_CHECK(s.node >= 0 && s.node <= 255);
    FUZZ_CHECK(names.insert(s.name).second && nodes.insert(s.node).second);
    FUZZ_CHECK(cfg.segment_of_node(s.node) == static_cast<int>(i));
  }
  std::size_t columns = 0;
  for (const marg_body::JointConfig& j : cfg.joints) {
    FUZZ_CHECK(!j.name.empty());
    FUZZ_CHECK(j.parent < cfg.segments.size() && j.child < cfg.segments.size() && j.parent != j.child);
    const std::size_t n_names = marg_body::angle_names(j.type).size();
    FUZZ_CHECK(!j.angles.empty());
    for (const std::size_t a : j.angles) FUZZ_CHECK(a < n_names);
    columns += j.angles.size();
  }
  FUZZ_CHECK(cfg.joint_columns().size() == columns);
  FUZZ_CHECK(cfg.heading_segment < cfg.segments.size());
  FUZZ_CHECK(cfg.heading_axis.allFinite() && std::fabs(cfg.heading_axis.norm() - 1.0) < 1e-12);
  FUZZ_CHECK(std::isfinite(cfg.calibration_start_s) && cfg.calibration_start_s >= 0.0);
  FUZZ_CHECK(std::isfinite(cfg.still_s) && cfg.still_s > 0.0);
  marg_body::BodyConfig again;
  std::string err2;
  FUZZ_CHECK(marg_body::parse_body_config(text, "fuzz.json", again, err2));
  FUZZ_CHECK(same(cfg, again));
  return 0;
}
