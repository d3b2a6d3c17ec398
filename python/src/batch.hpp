// The batch loop of the Python module, free of pybind11 so that marg-py-ref's benchmark runs the
// same code without the interpreter: samples made from the caller's arrays by the tools' own
// conversion (marg_host::SampleConverter), the core's update, and the four outputs written
// through raw pointers.
//
// Why in blocks: a sample converted and handed straight to update() is read back from the
// stack by wider loads than the stores that built it (a store-forwarding stall on x86), and for
// a cheap core such as FQA that stall cost about as much as the update. Converting a block of
// samples first and then updating over it gives the same samples in the same order, so the
// results are unchanged bit for bit.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "marg/agof.hpp"
#include "marg/agof_fixed.hpp"
#include "marg/fixed_boundary.hpp"
#include "marg/fqa.hpp"
#include "marg/gda.hpp"
#include "marg/kf.hpp"
#include "marg_host/recording.hpp"

namespace marg_py {

/// The caller's arrays, C order: t (N,) s; gyr, acc, mag (N,3) rad/s, m/s², µT; mag_new (N,)
/// 1/0/-1 or nullptr (then every sample is -1: fresh when the value changed).
struct BatchIn {
  const double* t = nullptr;
  const double* gyr = nullptr;
  const double* acc = nullptr;
  const double* mag = nullptr;
  const std::int8_t* mag_new = nullptr;
};

/// Outputs, N rows each: quat (N,4) NaN before initialisation; status, flags (N,);
/// bias (N,3) rad/s, or nullptr for a core without a bias estimate.
struct BatchOut {
  float* quat = nullptr;
  std::uint8_t* status = nullptr;
  std::uint16_t* flags = nullptr;
  float* bias = nullptr;
};

/// Every core behind one shape: `Input` (what update() takes), `prepare` (the SI sample → it),
/// update(), initialised(), quat(), flags(), bias() where the core has one.
struct AgofCore {
  using Settings = marg::AgofSettings;
  using Input = marg::MargSample;
  static constexpr bool kHasBias = true;
  explicit AgofCore(const Settings& s) : f(s) {}
  marg::Agof f;
  static const Input& prepare(const marg::MargSample& s) { return s; }
  marg::UpdateStatus update(const Input& s) { return f.update(s); }
  bool initialised() const { return f.initialised(); }
  const marg::Quat& quat() const { return f.orientation(); }
  std::uint16_t flags() const { return f.diagnostics().flags; }
  const marg::Vec3& bias() const { return f.diagnostics().gyro_bias; }
  void reset() { f.reset(); }
};

/// The fixed core as marg-eval runs it (marg::to_fixed at the boundary, Q30 → float after).
struct AgofFixedCore {
  using Settings = marg::AgofSettings;
  using Input = marg::MargSampleQ;
  static constexpr bool kHasBias = true;
  explicit AgofFixedCore(const Settings& s) : f(marg::to_fixed(s)) {}
  marg::AgofFixed f;
  static Input prepare(const marg::MargSample& s) { return marg::to_fixed(s); }
  marg::UpdateStatus update(const Input& s) { return f.update(s); }
  bool initialised() const { return f.initialised(); }
  marg::Quat quat() const { return marg::to_float(f.orientation()); }
  std::uint16_t flags() const { return f.diagnostics().flags; }
  marg::Vec3 bias() const {
    const auto& b = f.diagnostics().gyro_bias_q30;
    constexpr float k = 1.0f / 1073741824.0f;
    return marg::Vec3(static_cast<float>(b[0]) * k, static_cast<float>(b[1]) * k, static_cast<float>(b[2]) * k);
  }
  void reset() { f.reset(); }
};

template <typename Core, typename S, bool HasBias>
struct PlainCore {
  using Settings = S;
  using Input = marg::MargSample;
  static constexpr bool kHasBias = HasBias;
  explicit PlainCore(const Settings& s) : f(s) {}
  Core f;
  static const Input& prepare(const marg::MargSample& s) { return s; }
  marg::UpdateStatus update(const Input& s) { return f.update(s); }
  bool initialised() const { return f.initialised(); }
  const marg::Quat& quat() const { return f.orientation(); }
  std::uint16_t flags() const { return f.diagnostics().flags; }
  marg::Vec3 bias() const {
    if constexpr (HasBias) return f.gyro_bias();
    return marg::Vec3::Zero();
  }
  void reset() { f.reset(); }
};
using GdaCore = PlainCore<marg::Gda, marg::GdaSettings, true>;
using KfCore = PlainCore<marg::Kf, marg::KfSettings, true>;
using FqaCore = PlainCore<marg::Fqa, marg::FqaSettings, false>;  // no gyro, no bias

/// Samples per block: 64 × 48 B in the converter's buffer stays in L1.
constexpr std::size_t kBlock = 64;

/// Runs `core` over rows [0, n): the converter's state carries over between calls, so calls
/// over consecutive chunks give what one call over the whole series gives.
template <typename Core>
void run_batch(Core& core, marg_host::SampleConverter& conv, std::size_t n, const BatchIn& in, const BatchOut& out) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  typename Core::Input buf[kBlock];
  for (std::size_t i0 = 0; i0 < n; i0 += kBlock) {
    const std::size_t m = std::min(kBlock, n - i0);
    for (std::size_t j = 0; j < m; ++j) {
      const std::size_t i = i0 + j;
      buf[j] = Core::prepare(conv.convert(in.t[i], in.gyr + 3 * i, in.acc + 3 * i, in.mag + 3 * i,
                                          in.mag_new != nullptr ? in.mag_new[i] : -1));
    }
    for (std::size_t j = 0; j < m; ++j) {
      const std::size_t i = i0 + j;
      out.status[i] = static_cast<std::uint8_t>(core.update(buf[j]));
      out.flags[i] = core.flags();
      float* q = out.quat + 4 * i;
      if (core.initialised()) {
        const marg::Quat& qc = core.quat();
        q[0] = qc[0];
        q[1] = qc[1];
        q[2] = qc[2];
        q[3] = qc[3];
      } else {
        q[0] = q[1] = q[2] = q[3] = kNaN;
      }
      if constexpr (Core::kHasBias) {
        if (out.bias != nullptr) {
          const marg::Vec3& b = core.bias();
          out.bias[3 * i] = b[0];
          out.bias[3 * i + 1] = b[1];
          out.bias[3 * i + 2] = b[2];
        }
      }
    }
  }
}

}  // namespace marg_py
