// libFuzzer harness: the calibration record loader (app::parse_calibration over the two A/B
// slots of calib/ab_store.hpp, then Calibration::deserialise). The first input byte splits
// the rest into slot A and slot B.
// Checks: on anything but Ok the calibration is untouched; an accepted record has finite
// values, positive scales and rotations as mountings, and serialises and loads back to the
// same values; the slot pick agrees with parsing each slot alone.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "app/calibration.hpp"
#include "calib/ab_store.hpp"
#include "fuzz_check.hpp"

namespace {

bool finite(const float* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

bool rotation(const float (&m)[9]) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      double dot = 0.0;
      for (int k = 0; k < 3; ++k) dot += static_cast<double>(m[3 * r + k]) * m[3 * c + k];
      if (std::fabs(dot - (r == c ? 1.0 : 0.0)) > 1e-3) return false;
    }
  const double det = static_cast<double>(m[0]) * (m[4] * m[8] - m[5] * m[7]) -
                     static_cast<double>(m[1]) * (m[3] * m[8] - m[5] * m[6]) +
                     static_cast<double>(m[2]) * (m[3] * m[7] - m[4] * m[6]);
  return det > 0.0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t rest = size - 1;
  const std::size_t split = rest * data[0] / 255u;
  const hal::ConstBytes a(data + 1, split), b(data + 1 + split, rest - split);

  app::Calibration cal;
  cal.gyro_bias_rad_s[0] = 123.0f;  // a marker: untouched on failure
  std::uint8_t before[sizeof(app::Calibration)];
  std::memcpy(before, &cal, sizeof cal);
  const hal::Status st = app::parse_calibration(a, b, cal);
  const calib::ab::Pick p = calib::ab::pick(a, b);
  if (st != hal::Status::Ok) {
    FUZZ_CHECK(std::memcmp(before, &cal, sizeof cal) == 0);
    FUZZ_CHECK(st == hal::Status::NotFound || st == hal::Status::Corrupt || st == hal::Status::WrongId);
    return 0;
  }
  FUZZ_CHECK(p.status == hal::Status::Ok && (p.slot == 0 || p.slot == 1));
  const calib::ab::Slot alone = calib::ab::parse_slot(p.slot == 0 ? a : b);
  FUZZ_CHECK(alone.status == hal::Status::Ok && alone.seq == p.record.seq && alone.version == p.record.version);
  FUZZ_CHECK(finite(cal.gyro_bias_rad_s, 3) && finite(cal.acc_offset_m_s2, 3) && finite(cal.acc_scale, 3) &&
             finite(cal.mag_hard_iron_uT, 3) && finite(cal.mag_soft_iron, 9));
  for (float k : cal.acc_scale) FUZZ_CHECK(k > 0.0f);
  FUZZ_CHECK(rotation(cal.imu_mount) && rotation(cal.mag_mount));
  // Round trip.
  std::uint8_t buf[app::Calibration::kBytes];
  cal.serialise(buf);
  app::Calibration back;
  FUZZ_CHECK(back.deserialise(app::Calibration::kVersion, hal::ConstBytes(buf, sizeof buf)));
  std::uint8_t again[app::Calibration::kBytes];
  back.serialise(again);
  FUZZ_CHECK(std::memcmp(buf, again, sizeof buf) == 0);
  return 0;
}
