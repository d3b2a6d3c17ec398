// Recording files: the project's CSV format (docs/recording-format.md), plain or gzip'd.
// The reader streams row by row, checks every row and reports the first problem with the
// file name and line number; it never throws.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "marg/conventions.hpp"
#include "marg/sample.hpp"

namespace marg_host {

using Vec3d = marg::Vec3T<double>;
using Quatd = marg::QuatT<double>;

enum class TruthFrame : std::uint8_t { ENU, NWU };

/// One row, in the file's units (SI: s, rad/s, m/s², µT).
struct RecordingRow {
  double t_s = 0.0;
  Vec3d gyr = Vec3d::Zero();
  Vec3d acc = Vec3d::Zero();
  Vec3d mag = Vec3d::Zero();
  Quatd truth = Quatd::Constant(std::numeric_limits<double>::quiet_NaN());  ///< in truth_frame
  bool movement = true;  ///< counts in the error metrics
  int mag_new = -1;      ///< 1/0 from a `mag_new` column, -1 when the file has none
};

struct ReadError {
  std::string file;
  std::size_t line = 0;  ///< 1-based; 0 when the file could not be opened at all
  std::string message;
  [[nodiscard]] std::string str() const;
};

class RecordingReader {
 public:
  RecordingReader() = default;
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;

  /// Opens the file (gzip or plain, detected from content) and parses its header.
  [[nodiscard]] bool open(const std::string& path);
  /// Reads the next row. Returns false at the end of the file or on an error; tell them
  /// apart with failed().
  [[nodiscard]] bool next(RecordingRow& row);

  [[nodiscard]] bool failed() const { return failed_; }
  [[nodiscard]] const ReadError& error() const { return error_; }
  [[nodiscard]] bool has_truth() const { return col_quat_[0] >= 0; }
  [[nodiscard]] bool has_movement() const { return col_movement_ >= 0; }
  [[nodiscard]] TruthFrame truth_frame() const { return truth_frame_; }
  [[nodiscard]] std::size_t line() const { return line_; }

 private:
  bool fail(const std::string& msg);
  bool read_line(std::string& out);
  bool parse_header(const std::string& header);

  void* gz_ = nullptr;  // gzFile, kept opaque so zlib.h stays out of this header
  std::string path_;
  std::size_t line_ = 0;
  std::size_t ncols_ = 0;
  int col_t_ = -1;
  int col_gyr_[3] = {-1, -1, -1};
  int col_acc_[3] = {-1, -1, -1};
  int col_mag_[3] = {-1, -1, -1};
  int col_quat_[4] = {-1, -1, -1, -1};
  int col_movement_ = -1;
  int col_mag_new_ = -1;
  TruthFrame truth_frame_ = TruthFrame::ENU;
  bool have_prev_t_ = false;
  double prev_t_ = 0.0;
  bool failed_ = false;
  ReadError error_;
  std::string buf_;
  std::string rbuf_;       // bytes read from the file, not yet returned as lines
  std::size_t rpos_ = 0;   // start of the next line in rbuf_
  bool rbuf_eof_ = false;  // the file has no more bytes
  std::vector<double> values_;
};

/// A whole recording in memory (several filters are run over one load).
struct Recording {
  std::string path;
  std::string name;  ///< file name without folder and .csv/.csv.gz
  std::vector<RecordingRow> rows;
  bool has_truth = false;
  bool has_movement = false;
  TruthFrame truth_frame = TruthFrame::ENU;
};

[[nodiscard]] bool load_recording(const std::string& path, Recording& out, ReadError& err);

/// Truth of a row as a sensor→NWU quaternion (NaN where the reference is missing).
[[nodiscard]] Quatd truth_nwu(const Recording& rec, std::size_t i);

/// Turns rows into core samples: µs time stamps; the magnetometer counts as fresh when a
/// `mag_new` column says so or, without one, when its value differs from the previous row
/// (BROAD holds the last magnetometer value between its slower updates).
class SampleConverter {
 public:
  [[nodiscard]] marg::MargSample convert(const RecordingRow& row) {
    return convert(row.t_s, row.gyr.data(), row.acc.data(), row.mag.data(), row.mag_new);
  }
  /// The same from the channels as plain values (s; 3 × rad/s, m/s², µT; mag_new as in a row),
  /// for callers holding arrays (the Python module): no row is built.
  [[nodiscard]] marg::MargSample convert(double t_s, const double* gyr, const double* acc, const double* mag,
                                         int mag_new) {
    marg::MargSample s;
    s.t_us = static_cast<std::int64_t>(std::llround(t_s * 1e6));
    for (int k = 0; k < 3; ++k) {
      s.gyr[k] = static_cast<float>(gyr[k]);
      s.acc[k] = static_cast<float>(acc[k]);
      s.mag[k] = static_cast<float>(mag[k]);
    }
    const bool changed = !have_prev_ || mag[0] != prev_mag_[0] || mag[1] != prev_mag_[1] || mag[2] != prev_mag_[2];
    s.mag_fresh = mag_new >= 0 ? mag_new == 1 : changed;
    for (int k = 0; k < 3; ++k) prev_mag_[k] = mag[k];
    have_prev_ = true;
    return s;
  }

 private:
  bool have_prev_ = false;
  double prev_mag_[3] = {0.0, 0.0, 0.0};
};

/// Writer for the same format (used by the scenario generator and tests). Gzip when the
/// path ends in .gz. `with_truth` adds quat_w..z (in NWU, declared in the header comment).
class RecordingWriter {
 public:
  ~RecordingWriter();
  [[nodiscard]] bool open(const std::string& path, bool with_truth, bool with_mag_new);
  [[nodiscard]] bool write(const RecordingRow& row);
  [[nodiscard]] bool close();

 private:
  void* gz_ = nullptr;
  bool with_truth_ = false;
  bool with_mag_new_ = false;
  std::string buf_;
};

}  // namespace marg_host
