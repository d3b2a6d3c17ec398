// The OpenSim orientation file writer and reader (sto.hpp).
#include "marg_body/sto.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "marg_host/text.hpp"

namespace marg_body {
namespace {

bool parse_double(const std::string& s, double& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  v = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0' && errno != ERANGE;
}

}  // namespace

bool write_sto(const std::string& path, const StoTable& t, std::string& error) {
  if (!(t.data_rate_hz > 0.0) || !std::isfinite(t.data_rate_hz)) {
    error = "DataRate must be > 0";
    return false;
  }
  for (const std::string& l : t.labels)
    if (l.empty() || l.find_first_of("\t,\n") != std::string::npos) {
      error = "bad column label '" + l + "' (empty, or has a tab, comma or newline)";
      return false;
    }
  if (t.quats.size() != t.time_s.size()) {
    error = "time and rows differ in length";
    return false;
  }
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    error = "cannot open " + path + " for writing";
    return false;
  }
  std::fprintf(f, "DataRate=%.6f\nDataType=Quaternion\nversion=3\nOpenSimVersion=%s\nendheader\ntime",
               t.data_rate_hz, t.opensim_version.c_str());
  for (const std::string& l : t.labels) std::fprintf(f, "\t%s", l.c_str());
  std::fputc('\n', f);
  for (std::size_t r = 0; r < t.time_s.size(); ++r) {
    if (t.quats[r].size() != t.labels.size()) {
      std::fclose(f);
      error = "row " + std::to_string(r) + " has " + std::to_string(t.quats[r].size()) +
              " cells for " + std::to_string(t.labels.size()) + " columns";
      return false;
    }
    std::fprintf(f, "%.6f", t.time_s[r]);
    for (const marg::QuatT<double>& q : t.quats[r]) {
      if (!q.allFinite()) std::fputs("\tnan,nan,nan,nan", f);
      else  // + 0.0 turns -0 into 0
        std::fprintf(f, "\t%.9f,%.9f,%.9f,%.9f", q[0] + 0.0, q[1] + 0.0, q[2] + 0.0, q[3] + 0.0);
    }
    std::fputc('\n', f);
  }
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) {
    error = "write error on " + path;
    return false;
  }
  return true;
}

bool read_sto(const std::string& path, StoTable& t, std::string& error) {
  t = StoTable{};
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot open";
    return false;
  }
  std::size_t line_no = 0;
  auto fail = [&](const std::string& msg) {
    error = path + ":" + std::to_string(line_no) + ": " + msg;
    return false;
  };
  std::string line;
  bool have_rate = false, have_type = false, have_version = false, ended = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line == "endheader") {
      ended = true;
      break;
    }
    const std::size_t eq = line.find('=');
    if (eq == std::string::npos) continue;  // a free-text header line (a file name) is allowed
    const std::string key = line.substr(0, eq), value = line.substr(eq + 1);
    if (key == "DataRate") {
      if (!parse_double(value, t.data_rate_hz) || !(t.data_rate_hz > 0.0)) return fail("bad DataRate '" + value + "'");
      have_rate = true;
    } else if (key == "DataType") {
      if (value != "Quaternion") return fail("DataType is '" + value + "', not Quaternion");
      have_type = true;
    } else if (key == "version") {
      if (value != "3") return fail("version is '" + value + "', not 3");
      have_version = true;
    } else if (key == "OpenSimVersion") {
      t.opensim_version = value;
    }
  }
  if (!ended) return fail("no endheader line");
  if (!have_rate) return fail("header has no DataRate");
  if (!have_type) return fail("header has no DataType");
  if (!have_version) return fail("header has no version");
  if (!std::getline(in, line)) {
    ++line_no;
    return fail("no column line after endheader");
  }
  ++line_no;
  std::vector<std::string> cols = marg_host::split_fields(line, '\t');
  if (cols.empty() || cols[0] != "time") return fail("the first column is not 'time'");
  t.labels.assign(cols.begin() + 1, cols.end());
  if (t.labels.empty()) return fail("no orientation columns");
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string> cells = marg_host::split_fields(line, '\t');
    if (cells.size() != t.labels.size() + 1)
      return fail(std::to_string(cells.size()) + " cells, expected " + std::to_string(t.labels.size() + 1));
    double time = 0.0;
    if (!parse_double(cells[0], time)) return fail("bad time '" + cells[0] + "'");
    if (!t.time_s.empty() && !(time > t.time_s.back())) return fail("time does not increase");
    std::vector<marg::QuatT<double>> row;
    for (std::size_t c = 1; c < cells.size(); ++c) {
      const std::vector<std::string> parts = marg_host::split_fields(cells[c], ',');
      marg::QuatT<double> q;
      if (parts.size() != 4) return fail("cell '" + cells[c] + "' is not w,x,y,z");
      for (int k = 0; k < 4; ++k)
        if (!parse_double(parts[static_cast<std::size_t>(k)], q[k])) return fail("cell '" + cells[c] + "' is not w,x,y,z");
      // A gap is nan in all four; anything else must be a unit quaternion (to 1e-3, room for
      // files written with few digits).
      const bool gap = std::isnan(q[0]) && std::isnan(q[1]) && std::isnan(q[2]) && std::isnan(q[3]);
      if (!gap) {
        const double nq = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (!std::isfinite(nq) || std::fabs(nq - 1.0) > 1e-3)
          return fail("cell '" + cells[c] + "' is not a unit quaternion nor a gap (nan,nan,nan,nan)");
      }
      row.push_back(q);
    }
    t.time_s.push_back(time);
    t.quats.push_back(std::move(row));
  }
  return true;
}

}  // namespace marg_body
