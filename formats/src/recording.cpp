// Recording CSV reader/writer (format: docs/recording-format.md).
#include "marg_host/recording.hpp"

#include <zlib.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

namespace marg_host {
namespace {

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t' || s[a] == '\r')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t' || s[b - 1] == '\r')) --b;
  return s.substr(a, b - a);
}

// Splits "name[unit]" into name and unit ("" when no unit is given).
void split_unit(const std::string& col, std::string& name, std::string& unit) {
  const auto open = col.find('[');
  if (open != std::string::npos && col.back() == ']') {
    name = trim(col.substr(0, open));
    unit = col.substr(open + 1, col.size() - open - 2);
  } else {
    name = col;
    unit.clear();
  }
}

const char* expected_unit(const std::string& name) {
  if (name == "t") return "s";
  if (name.rfind("gyr_", 0) == 0) return "rad/s";
  if (name.rfind("acc_", 0) == 0) return "m/s^2";
  if (name.rfind("mag_", 0) == 0 && name != "mag_new") return "uT";
  return "";
}

bool parse_double(const char* b, const char* e, double& out) {
  while (b < e && (*b == ' ' || *b == '\t')) ++b;
  while (e > b && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r')) --e;
  if (b == e) return false;
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e;
}

}  // namespace

std::string ReadError::str() const {
  if (line == 0) return file + ": " + message;
  return file + ":" + std::to_string(line) + ": " + message;
}

RecordingReader::~RecordingReader() {
  if (gz_ != nullptr) gzclose(static_cast<gzFile>(gz_));
}

bool RecordingReader::fail(const std::string& msg) {
  failed_ = true;
  error_ = ReadError{path_, line_, msg};
  return false;
}

bool RecordingReader::read_line(std::string& out) {
  out.clear();
  auto* gz = static_cast<gzFile>(gz_);
  for (;;) {
    const auto nl = rbuf_.find('\n', rpos_);
    if (nl != std::string::npos || rbuf_eof_) {
      const std::size_t end = nl != std::string::npos ? nl : rbuf_.size();
      if (nl == std::string::npos && rpos_ == end) return false;  // clean end of file
      out.assign(rbuf_, rpos_, end - rpos_);
      rpos_ = nl != std::string::npos ? nl + 1 : end;
      ++line_;
      if (!out.empty() && out.back() == '\r') out.pop_back();
      // A NUL byte is no text (binary data, or a zero-filled tail after a power loss): refuse
      // the file rather than read the line short.
      if (out.find('\0') != std::string::npos) return fail("NUL byte in the line (binary data?)");
      return true;
    }
    // Refill: keep the unread part of the current line, append the next block.
    rbuf_.erase(0, rpos_);
    rpos_ = 0;
    char chunk[1 << 14];
    const int n = gzread(gz, chunk, sizeof chunk);
    if (n < 0) {
      int errnum = 0;
      const char* msg = gzerror(gz, &errnum);
      ++line_;
      return fail(std::string("read error (truncated or corrupt gzip?): ") + msg);
    }
    if (n == 0) {
      int errnum = 0;
      const char* msg = gzerror(gz, &errnum);
      if (errnum != Z_OK && errnum != Z_STREAM_END) {
        ++line_;
        return fail(std::string("read error (truncated or corrupt gzip?): ") + msg);
      }
      rbuf_eof_ = true;
    }
    rbuf_.append(chunk, static_cast<std::size_t>(n));
  }
}

bool RecordingReader::open(const std::string& path) {
  path_ = path;
  line_ = 0;
  failed_ = false;
  have_prev_t_ = false;
  rbuf_.clear();
  rpos_ = 0;
  rbuf_eof_ = false;
  gz_ = gzopen(path.c_str(), "rb");
  if (gz_ == nullptr) return fail(std::string("cannot open: ") + std::strerror(errno));
  gzbuffer(static_cast<gzFile>(gz_), 1 << 16);
  std::string header;
  for (;;) {
    if (!read_line(header)) {
      if (failed_) return false;
      return fail("empty file: no header row");
    }
    const std::string t = trim(header);
    if (t.empty()) continue;
    if (t[0] == '#') {
      // "# truth_frame: NWU" style metadata
      const auto p = t.find("truth_frame:");
      if (p != std::string::npos) {
        const std::string v = trim(t.substr(p + 12));
        if (v == "ENU") truth_frame_ = TruthFrame::ENU;
        else if (v == "NWU") truth_frame_ = TruthFrame::NWU;
        else return fail("unknown truth_frame '" + v + "' (ENU or NWU)");
      }
      continue;
    }
    break;
  }
  return parse_header(header);
}

bool RecordingReader::parse_header(const std::string& header) {
  std::vector<std::string> cols;
  std::size_t start = 0;
  for (;;) {
    const auto comma = header.find(',', start);
    cols.push_back(trim(header.substr(start, comma == std::string::npos ? std::string::npos
                                                                         : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  ncols_ = cols.size();
  const char* axes[] = {"x", "y", "z"};
  const char* qaxes[] = {"w", "x", "y", "z"};
  for (std::size_t i = 0; i < cols.size(); ++i) {
    std::string name, unit;
    split_unit(cols[i], name, unit);
    const char* want = expected_unit(name);
    if (!unit.empty() && unit != want && !(std::string(want) == "m/s^2" && unit == "m/s2"))
      return fail("column '" + name + "' has unit '" + unit + "', expected '" + want + "'");
    const int idx = static_cast<int>(i);
    if (name == "t") col_t_ = idx;
    else if (name == "movement") col_movement_ = idx;
    else if (name == "mag_new") col_mag_new_ = idx;
    for (int a = 0; a < 3; ++a) {
      if (name == std::string("gyr_") + axes[a]) col_gyr_[a] = idx;
      if (name == std::string("acc_") + axes[a]) col_acc_[a] = idx;
      if (name == std::string("mag_") + axes[a]) col_mag_[a] = idx;
    }
    for (int a = 0; a < 4; ++a)
      if (name == std::string("quat_") + qaxes[a]) col_quat_[a] = idx;
  }
  std::string missing;
  if (col_t_ < 0) missing += " t";
  for (int a = 0; a < 3; ++a) {
    if (col_gyr_[a] < 0) missing += std::string(" gyr_") + axes[a];
    if (col_acc_[a] < 0) missing += std::string(" acc_") + axes[a];
    if (col_mag_[a] < 0) missing += std::string(" mag_") + axes[a];
  }
  if (!missing.empty()) return fail("header lacks required column(s):" + missing);
  const int nq = (col_quat_[0] >= 0) + (col_quat_[1] >= 0) + (col_quat_[2] >= 0) + (col_quat_[3] >= 0);
  if (nq != 0 && nq != 4) return fail("header has only some of quat_w, quat_x, quat_y, quat_z");
  values_.assign(ncols_, 0.0);
  return true;
}

bool RecordingReader::next(RecordingRow& row) {
  if (failed_ || gz_ == nullptr) return false;
  for (;;) {
    if (!read_line(buf_)) return false;
    if (!trim(buf_).empty()) break;  // blank lines are allowed (e.g. a trailing one)
  }
  const char* p = buf_.data();
  const char* end = p + buf_.size();
  std::size_t n = 0;
  while (true) {
    const char* comma = static_cast<const char*>(std::memchr(p, ',', static_cast<std::size_t>(end - p)));
    const char* fe = comma != nullptr ? comma : end;
    if (n >= ncols_) return fail("too many columns: expected " + std::to_string(ncols_));
    if (!parse_double(p, fe, values_[n]))
      return fail("column " + std::to_string(n + 1) + ": not a number: '" +
                  trim(std::string(p, fe)) + "'");
    ++n;
    if (comma == nullptr) break;
    p = comma + 1;
  }
  if (n != ncols_)
    return fail("expected " + std::to_string(ncols_) + " columns, found " + std::to_string(n));
  const auto v = [&](int c) { return values_[static_cast<std::size_t>(c)]; };
  row.t_s = v(col_t_);
  if (!std::isfinite(row.t_s)) return fail("time stamp is not finite");
  if (have_prev_t_ && !(row.t_s > prev_t_))
    return fail("time does not increase (" + std::to_string(row.t_s) + " after " +
                std::to_string(prev_t_) + ")");
  prev_t_ = row.t_s;
  have_prev_t_ = true;
  for (int a = 0; a < 3; ++a) {
    row.gyr[a] = v(col_gyr_[a]);
    row.acc[a] = v(col_acc_[a]);
    row.mag[a] = v(col_mag_[a]);
  }
  // Sensor channels may be NaN (a dropped reading is data, not a format error): the filter
  // cores decide what to do with them.
  if (col_quat_[0] >= 0)
    for (int a = 0; a < 4; ++a) row.truth[a] = v(col_quat_[a]);
  row.movement = col_movement_ < 0 || v(col_movement_) != 0.0;
  row.mag_new = col_mag_new_ < 0 ? -1 : (v(col_mag_new_) != 0.0 ? 1 : 0);
  return true;
}

bool load_recording(const std::string& path, Recording& out, ReadError& err) {
  RecordingReader r;
  out = Recording{};
  out.path = path;
  std::string base = path.substr(path.find_last_of('/') == std::string::npos ? 0 : path.find_last_of('/') + 1);
  for (const char* ext : {".gz", ".csv"})
    if (base.size() > std::strlen(ext) && base.compare(base.size() - std::strlen(ext), std::string::npos, ext) == 0)
      base.resize(base.size() - std::strlen(ext));
  out.name = base;
  if (!r.open(path)) {
    err = r.error();
    return false;
  }
  out.has_truth = r.has_truth();
  out.has_movement = r.has_movement();
  out.truth_frame = r.truth_frame();
  out.rows.reserve(65536);
  RecordingRow row;
  while (r.next(row)) out.rows.push_back(row);
  if (r.failed()) {
    err = r.error();
    return false;
  }
  if (out.rows.empty()) {
    err = ReadError{path, r.line(), "no data rows"};
    return false;
  }
  return true;
}

Quatd truth_nwu(const Recording& rec, std::size_t i) {
  const Quatd& q = rec.rows[i].truth;
  if (!q.allFinite()) return Quatd::Constant(std::numeric_limits<double>::quiet_NaN());
  return rec.truth_frame == TruthFrame::ENU ? marg::enu_to_nwu<double>(q) : q;
}

RecordingWriter::~RecordingWriter() {
  if (gz_ != nullptr) gzclose(static_cast<gzFile>(gz_));
}

bool RecordingWriter::open(const std::string& path, bool with_truth, bool with_mag_new) {
  const bool gz = path.size() > 3 && path.compare(path.size() - 3, 3, ".gz") == 0;
  gz_ = gzopen(path.c_str(), gz ? "wb6" : "wbT");  // T: transparent (plain) write
  if (gz_ == nullptr) return false;
  with_truth_ = with_truth;
  with_mag_new_ = with_mag_new;
  std::string h;
  if (with_truth) h += "# truth_frame: NWU\n";
  h += "t[s],gyr_x[rad/s],gyr_y[rad/s],gyr_z[rad/s],acc_x[m/s^2],acc_y[m/s^2],acc_z[m/s^2],"
       "mag_x[uT],mag_y[uT],mag_z[uT]";
  if (with_truth) h += ",quat_w,quat_x,quat_y,quat_z,movement";
  if (with_mag_new) h += ",mag_new";
  h += "\n";
  return gzputs(static_cast<gzFile>(gz_), h.c_str()) >= 0;
}

bool RecordingWriter::write(const RecordingRow& r) {
  if (gz_ == nullptr) return false;
  char line[512];
  int n = std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g",
                        r.t_s, r.gyr[0], r.gyr[1], r.gyr[2], r.acc[0], r.acc[1], r.acc[2],
                        r.mag[0], r.mag[1], r.mag[2]);
  buf_.assign(line, static_cast<std::size_t>(n));
  if (with_truth_) {
    n = std::snprintf(line, sizeof line, ",%.9g,%.9g,%.9g,%.9g,%d", r.truth[0], r.truth[1],
                      r.truth[2], r.truth[3], r.movement ? 1 : 0);
    buf_.append(line, static_cast<std::size_t>(n));
  }
  if (with_mag_new_) buf_ += (r.mag_new == 0 ? ",0" : ",1");
  buf_ += '\n';
  return gzwrite(static_cast<gzFile>(gz_), buf_.data(), static_cast<unsigned>(buf_.size())) ==
         static_cast<int>(buf_.size());
}

bool RecordingWriter::close() {
  if (gz_ == nullptr) return false;
  const int rc = gzclose(static_cast<gzFile>(gz_));
  gz_ = nullptr;
  return rc == Z_OK;
}

}  // namespace marg_host
