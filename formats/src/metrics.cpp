// Error metrics, see metrics.hpp. The BROAD formulas follow the dataset's README
// (../shared/data/broad/README.md): e = q_est ⊗ q_ref*, total 2·acos|e_w|,
// heading 2·atan|e_z/e_w|, inclination 2·acos√(e_w²+e_z²).
#include "marg_host/metrics.hpp"

#include <cmath>

namespace marg_host {
namespace {
constexpr double kDeg = 180.0 / 3.14159265358979323846;
double wrap_deg(double a) {
  a = std::fmod(a + 180.0, 360.0);
  if (a < 0) a += 360.0;
  return a - 180.0;
}
}  // namespace

SampleError sample_error(const Quatd& est, const Quatd& ref) {
  const Quatd e = marg::quat_mul<double>(est.normalized(), marg::quat_conj<double>(ref.normalized())).normalized();
  SampleError out;
  out.total = 2.0 * std::acos(std::fmin(1.0, std::fabs(e[0]))) * kDeg;
  out.heading = 2.0 * std::atan(std::fabs(e[3] / e[0])) * kDeg;
  out.inclination = 2.0 * std::acos(std::fmin(1.0, std::sqrt(e[0] * e[0] + e[3] * e[3]))) * kDeg;
  const auto ee = marg::euler_zyx<double>(est.normalized());
  const auto er = marg::euler_zyx<double>(ref.normalized());
  out.roll = wrap_deg((ee.roll - er.roll) * kDeg);
  out.pitch = wrap_deg((ee.pitch - er.pitch) * kDeg);
  out.yaw = wrap_deg((ee.yaw - er.yaw) * kDeg);
  return out;
}

void ErrorAccumulator::add(const SampleError& e) {
  sum_sq_.total += e.total * e.total;
  sum_sq_.heading += e.heading * e.heading;
  sum_sq_.inclination += e.inclination * e.inclination;
  sum_sq_.roll += e.roll * e.roll;
  sum_sq_.pitch += e.pitch * e.pitch;
  sum_sq_.yaw += e.yaw * e.yaw;
  ++n_;
}

SampleError ErrorAccumulator::rms() const {
  SampleError r;
  if (n_ == 0) {
    const double nan = std::nan("");
    return SampleError{nan, nan, nan, nan, nan, nan};
  }
  const double n = static_cast<double>(n_);
  r.total = std::sqrt(sum_sq_.total / n);
  r.heading = std::sqrt(sum_sq_.heading / n);
  r.inclination = std::sqrt(sum_sq_.inclination / n);
  r.roll = std::sqrt(sum_sq_.roll / n);
  r.pitch = std::sqrt(sum_sq_.pitch / n);
  r.yaw = std::sqrt(sum_sq_.yaw / n);
  return r;
}

bool counts(const Recording& rec, std::size_t i) {
  const RecordingRow& r = rec.rows[i];
  return r.movement && r.truth.allFinite();
}

}  // namespace marg_host
