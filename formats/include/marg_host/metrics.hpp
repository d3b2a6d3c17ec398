// Orientation error metrics: BROAD's official ones (total / heading / inclination, from the
// earth-frame error quaternion) and, as in the paper's Table I, RMS of roll/pitch/yaw error.
#pragma once

#include <cstddef>

#include "marg_host/recording.hpp"

namespace marg_host {

/// Errors of one sample, degrees.
struct SampleError {
  double total = 0, heading = 0, inclination = 0, roll = 0, pitch = 0, yaw = 0;
};

/// est and ref are sensor→earth quaternions in the same earth frame (any heading origin
/// common to both). Roll/pitch/yaw errors are ZYX Euler differences wrapped to ±180°.
[[nodiscard]] SampleError sample_error(const Quatd& est, const Quatd& ref);

/// Accumulates squared errors; rms() gives the per-trial RMSE in degrees.
class ErrorAccumulator {
 public:
  void add(const SampleError& e);
  [[nodiscard]] std::size_t count() const { return n_; }
  [[nodiscard]] SampleError rms() const;

 private:
  SampleError sum_sq_{};
  std::size_t n_ = 0;
};

/// Whether sample i of a recording counts (finite reference, inside the movement mask).
[[nodiscard]] bool counts(const Recording& rec, std::size_t i);

}  // namespace marg_host
