// marg-ctl --send: see send.hpp. JSON through nlohmann-json (Debian's nlohmann-json3-dev, the
// parser marg-calibrate writes with).
#include "marg_ctl/send.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

namespace marg_ctl {
namespace {

using nlohmann::json;

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

/// n numbers (a flat array, or a 3×3 nested one for n = 9) as " a b c ...".
bool numbers(const json& j, std::size_t n, std::string& out) {
  std::vector<double> v;
  if (j.is_array() && n == 9 && j.size() == 3 && j[0].is_array()) {
    for (const json& row : j) {
      if (!row.is_array() || row.size() != 3) return false;
      for (const json& x : row) {
        if (!x.is_number()) return false;
        v.push_back(x.get<double>());
      }
    }
  } else if (j.is_array() && j.size() == n) {
    for (const json& x : j) {
      if (!x.is_number()) return false;
      v.push_back(x.get<double>());
    }
  } else {
    return false;
  }
  out.clear();
  for (double x : v) {
    if (!std::isfinite(x)) return false;
    out += " " + num(x);
  }
  return true;
}

}  // namespace

bool calibration_commands_or_throw(const std::string& path, std::vector<std::string>& out, std::string& err);

bool calibration_commands(const std::string& path, std::vector<std::string>& out, std::string& err) {
  try {
    return calibration_commands_or_throw(path, out, err);
  } catch (const nlohmann::json::exception& e) {
    err = path + ": " + e.what();  // a field of the wrong type
    return false;
  }
}

bool calibration_commands_or_throw(const std::string& path, std::vector<std::string>& out, std::string& err) {
  std::ifstream f(path);
  if (!f) {
    err = path + ": cannot open";
    return false;
  }
  json j;
  try {
    j = json::parse(f);
  } catch (const json::parse_error& e) {
    err = path + ": JSON syntax error at byte " + std::to_string(e.byte);
    return false;
  }
  if (!j.is_object() || j.value("format", "") != "marg-calibration") {
    err = path + ": not a marg-calibration file (\"format\")";
    return false;
  }
  out.clear();
  auto add = [&](const json& part, const char* part_name, const char* key, const char* cmd, std::size_t n) {
    if (!part.contains(key)) {
      err = path + ": " + part_name + "." + key + " missing";
      return false;
    }
    std::string v;
    if (!numbers(part[key], n, v)) {
      err = path + ": " + part_name + "." + key + ": want " + std::to_string(n) + " finite numbers";
      return false;
    }
    out.push_back(std::string("cal set ") + cmd + v);
    return true;
  };
  if (j.contains("mounting")) {
    const json& m = j["mounting"];
    if (m.contains("imu") && !add(m, "mounting", "imu", "imu_mount", 9)) return false;
    if (m.contains("mag") && !add(m, "mounting", "mag", "mag_mount", 9)) return false;
  }
  auto ok = [&](const char* name) { return j.contains(name) && j[name].is_object() && j[name].value("status", "") == "ok"; };
  std::size_t parts = 0;
  if (ok("gyro")) {
    if (!add(j["gyro"], "gyro", "bias_rad_s", "gyro_bias", 3)) return false;
    ++parts;
  }
  if (ok("acc")) {
    if (!add(j["acc"], "acc", "offset_m_s2", "acc_offset", 3) || !add(j["acc"], "acc", "scale", "acc_scale", 3))
      return false;
    ++parts;
  }
  if (ok("mag")) {
    if (!add(j["mag"], "mag", "hard_iron_uT", "mag_hard", 3) || !add(j["mag"], "mag", "soft_iron", "mag_soft", 9))
      return false;
    ++parts;
  }
  if (parts == 0) {
    err = path + ": no part with status \"ok\" (gyro, acc, mag)";
    return false;
  }
  return true;
}

}  // namespace marg_ctl
