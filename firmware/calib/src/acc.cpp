// Accelerometer six-pose calibration (see acc.hpp).
#include "calib/acc.hpp"

#include <cmath>

#include "calib/linalg.hpp"

namespace calib {
namespace {

bool finite3(const V3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }
float norm3(const V3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }
float angle_between(const V3& a, const V3& b) {
  const float c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  return std::atan2(std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
}
V3 axis_dir(int d) {
  V3 v;
  v[d / 2] = (d % 2 == 0) ? 1.0f : -1.0f;
  return v;
}

}  // namespace

const char* to_string(PoseCheck c) {
  switch (c) {
    case PoseCheck::Collecting: return "collecting";
    case PoseCheck::Accepted: return "accepted";
    case PoseCheck::Replaced: return "replaced";
    case PoseCheck::Duplicate: return "duplicate";
    case PoseCheck::Moving: return "moving";
    case PoseCheck::NotGravity: return "not-gravity";
    case PoseCheck::Full: return "full";
    case PoseCheck::BadSamples: return "bad-samples";
  }
  return "?";
}

const char* to_string(AccRefusal r) {
  switch (r) {
    case AccRefusal::None: return "ok";
    case AccRefusal::TooFewPoses: return "too-few-poses";
    case AccRefusal::FacesMissing: return "faces-missing";
    case AccRefusal::IllConditioned: return "ill-conditioned";
    case AccRefusal::Implausible: return "implausible";
    case AccRefusal::ResidualTooLarge: return "residual-too-large";
  }
  return "?";
}

std::uint32_t describe(const AccResult& r, char* buf, std::uint32_t n) {
  if (n == 0) return 0;
  std::uint32_t k = 0;
  auto put = [&](const char* t) {
    for (; *t != '\0' && k + 1 < n; ++t) buf[k++] = *t;
    buf[k] = '\0';
  };
  put(to_string(r.refusal));
  if (r.missing != 0) {
    char t[40];
    direction_list(r.missing, t, sizeof t);
    put("; no pose with ");
    put(t);
    put(" up");
  }
  buf[k] = '\0';
  return k;
}

void AccCalibrator::reset() {
  n_poses_ = 0;
  last_ = PoseCheck::Collecting;
  open_ = bad_ = false;
  n_ = 0;
}

PoseCheck AccCalibrator::add(std::uint64_t t_us, const V3& a, const V3& w) {
  if (!open_) {
    open_ = true;
    bad_ = false;
    t0_ = t_us;
    a0_ = a;
    w0_ = w;
    n_ = 0;
    for (int i = 0; i < 3; ++i) sa_[i] = saa_[i] = sw_[i] = sww_[i] = 0.0f;
  }
  if (!finite3(a) || !finite3(w) || t_us < t0_) {
    bad_ = true;
  } else {
    for (int i = 0; i < 3; ++i) {
      const float da = a[i] - a0_[i], dw = w[i] - w0_[i];
      sa_[i] += da;
      saa_[i] += da * da;
      sw_[i] += dw;
      sww_[i] += dw * dw;
    }
    ++n_;
  }
  if (t_us >= t0_ && static_cast<float>(t_us - t0_) >= s_.pose_s * 1e6f) {
    open_ = false;
    last_ = close_block();
    return last_;
  }
  return PoseCheck::Collecting;
}

PoseCheck AccCalibrator::close_block() {
  if (bad_ || n_ < 3) return PoseCheck::BadSamples;
  const float n = static_cast<float>(n_);
  AccPose p;
  float sa = 0.0f, sw = 0.0f;
  for (int i = 0; i < 3; ++i) {
    const float ma = sa_[i] / n, mw = sw_[i] / n;
    p.mean_m_s2[i] = a0_[i] + ma;
    const float va = saa_[i] / n - ma * ma, vw = sww_[i] / n - mw * mw;
    sa = va > sa ? va : sa;
    sw = vw > sw ? vw : sw;
  }
  p.std_m_s2 = std::sqrt(sa);
  p.samples = n_;
  if (p.std_m_s2 > s_.max_acc_std_m_s2 || std::sqrt(sw) > s_.max_gyro_std_rad_s) return PoseCheck::Moving;
  if (std::fabs(norm3(p.mean_m_s2) - s_.g_m_s2) > s_.g_tolerance_m_s2) return PoseCheck::NotGravity;
  for (int k = 0; k < n_poses_; ++k) {
    if (angle_between(p.mean_m_s2, poses_[k].mean_m_s2) < s_.min_separation_rad) {
      if (p.std_m_s2 < poses_[k].std_m_s2) {
        poses_[k] = p;
        return PoseCheck::Replaced;
      }
      return PoseCheck::Duplicate;
    }
  }
  if (n_poses_ >= kMaxPoses) return PoseCheck::Full;
  poses_[n_poses_++] = p;
  return PoseCheck::Accepted;
}

std::uint32_t AccCalibrator::faces() const {
  std::uint32_t m = 0;
  for (int k = 0; k < n_poses_; ++k)
    for (int d = 0; d < kDirections; ++d)
      if (angle_between(poses_[k].mean_m_s2, axis_dir(d)) < s_.face_cone_rad) m |= 1u << d;
  return m;
}

namespace {
enum AccStage : std::uint8_t {
  kBegin, kFaces, kBefore, kIterZero, kIterPose, kCondCopy, kCondJacobi, kCond, kChol, kUpdate,
  kFinal, kFinalPose, kChecks, kDone,
};
}  // namespace

// The Gauss-Newton fit as a sequence of bounded items (a face test of one pose, one pose's
// rows, one Jacobi rotation, one Cholesky column, ...), every loop variable in the workspace:
// the operations and their order of the loop form, however the items are spread over calls.
void AccCalibrator::fit_begin(AccFitWork& w) const { w.stage = kBegin; }

bool AccCalibrator::fit_step(AccFitWork& w, std::uint32_t budget) const {
  std::uint32_t spent = 0;
  while (w.stage != kDone) {
    spent += fit_item(w);
    if (spent >= budget) break;
  }
  return w.stage == kDone;
}

AccResult AccCalibrator::fit(AccFitWork& w) const {
  fit_begin(w);
  while (!fit_step(w, 0xFFFFFFFFu)) {
  }
  return w.r;
}

std::uint32_t AccCalibrator::fit_item(AccFitWork& w) const {
  AccResult& r = w.r;
  const double g = static_cast<double>(s_.g_m_s2);
  switch (w.stage) {
    case kBegin:
      r = AccResult{};
      r.poses = n_poses_;
      w.faces = 0;
      w.q = 0;
      w.it = 0;
      w.stage = kFaces;
      return 5;
    case kFaces:  // faces(): one pose and one direction per item (an atan2 each)
      if (w.q < n_poses_) {
        const int d = w.it;
        if (angle_between(poses_[w.q].mean_m_s2, axis_dir(d)) < s_.face_cone_rad) w.faces |= 1u << d;
        if (++w.it == kDirections) {
          w.it = 0;
          ++w.q;
        }
        return 100;  // an atan2, a square root, 15 products and sums
      }
      r.missing = ~w.faces & ((1u << kDirections) - 1u);
      w.se = 0.0;
      w.q = 0;
      w.stage = kBefore;
      return 1;
    case kBefore:  // |a| − g of the raw poses, one pose per item
      if (w.q < n_poses_) {
        const double e = static_cast<double>(norm3(poses_[w.q++].mean_m_s2) - s_.g_m_s2);
        w.se += e * e;
        return 50;
      }
      r.residual_before_m_s2 = n_poses_ > 0 ? static_cast<float>(std::sqrt(w.se / n_poses_)) : 0.0f;
      if (n_poses_ < 6) {
        r.refusal = AccRefusal::TooFewPoses;
        w.stage = kDone;
      } else if (r.missing != 0) {
        r.refusal = AccRefusal::FacesMissing;
        w.stage = kDone;
      } else {
        for (int i = 0; i < 3; ++i) {
          w.o[i] = 0.0;
          w.k[i] = 1.0;
        }
        w.it = 0;
        w.stage = kIterZero;
      }
      return 10;
    case kIterZero:
      for (double& x : w.b) x = 0.0;
      for (double& x : w.n) x = 0.0;
      w.q = 0;
      w.stage = kIterPose;
      return 10;
    case kIterPose:  // one pose's rows of the Gauss-Newton normal equations
      if (w.q < n_poses_) {
        const AccPose& pose = poses_[w.q++];
        double d[3], u[3];
        for (int i = 0; i < 3; ++i) {
          d[i] = static_cast<double>(pose.mean_m_s2[i]) - w.o[i];
          u[i] = w.k[i] * d[i];
        }
        const double un = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        const double res = un - g;
        double J[6];
        for (int i = 0; i < 3; ++i) {
          J[i] = -w.k[i] * u[i] / un;
          J[3 + i] = d[i] * u[i] / un;
        }
        for (int i = 0; i < 6; ++i) {
          w.b[i] -= J[i] * res;
          for (int j = 0; j <= i; ++j) w.n[detail::tri(i, j)] += J[i] * J[j];
        }
        return 170;  // a square root, 6 divisions, 70 products and sums
      }
      if (w.it == 0) {
        w.stage = kCondCopy;
      } else {
        detail::cholesky_start(w.chol);
        w.stage = kChol;
      }
      return 1;
    case kCondCopy:
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j <= i; ++j) w.t[i][j] = w.t[j][i] = w.n[detail::tri(i, j)];
      detail::jacobi_start<6>(w.jac, nullptr);
      w.stage = kCondJacobi;
      return 10;
    case kCondJacobi: {
      const bool testing = w.jac.testing;
      if (detail::jacobi_step<6>(w.jac, w.t, nullptr)) w.stage = kCond;
      return testing ? 40 : 180;  // a rotation: 2 square roots, 3 divisions, 72 products
    }
    case kCond: {
      double lo = w.t[0][0], hi = w.t[0][0];
      for (int i = 0; i < 6; ++i) {
        const double x = w.t[i][i];
        lo = x < lo ? x : lo;
        hi = x > hi ? x : hi;
      }
      if (!(lo > 0.0) || hi / lo > 1e8) {
        r.refusal = AccRefusal::IllConditioned;
        w.stage = kDone;
        return 5;
      }
      detail::cholesky_start(w.chol);
      w.stage = kChol;
      return 5;
    }
    case kChol: {
      const int st = w.chol.stage, j = w.chol.j;
      if (detail::cholesky_step<6>(w.chol, w.n, w.b, w.step)) {
        if (w.chol.stage != 4) {
          r.refusal = AccRefusal::IllConditioned;
          w.stage = kDone;
        } else {
          w.stage = kUpdate;
        }
      }
      return st == 1 ? static_cast<std::uint32_t>(2 * (j + (5 - j) * (j + 1)) + 10 * (5 - j) + 40) : 90u;
    }
    case kUpdate: {
      double sn = 0.0;
      for (int i = 0; i < 3; ++i) {
        w.o[i] += w.step[i];
        w.k[i] += w.step[3 + i];
        sn += w.step[i] * w.step[i] + w.step[3 + i] * w.step[3 + i];
      }
      if (sn < 1e-20 || ++w.it >= 20) w.stage = kFinal;
      else w.stage = kIterZero;
      return 15;
    }
    case kFinal:
      w.se = 0.0;
      w.q = 0;
      w.stage = kFinalPose;
      return 1;
    case kFinalPose:
      if (w.q < n_poses_) {
        const AccPose& pose = poses_[w.q++];
        double u[3];
        for (int i = 0; i < 3; ++i) u[i] = w.k[i] * (static_cast<double>(pose.mean_m_s2[i]) - w.o[i]);
        const double e = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) - g;
        w.se += e * e;
        return 60;
      }
      w.stage = kChecks;
      return 1;
    case kChecks:
      for (int i = 0; i < 3; ++i) {
        r.offset_m_s2[i] = static_cast<float>(w.o[i]);
        r.scale[i] = static_cast<float>(w.k[i]);
      }
      r.residual_after_m_s2 = static_cast<float>(std::sqrt(w.se / n_poses_));
      r.refusal = AccRefusal::None;
      for (int i = 0; i < 3; ++i)
        if (!(std::fabs(r.offset_m_s2[i]) <= s_.max_offset_m_s2) || !(r.scale[i] >= s_.min_scale) ||
            !(r.scale[i] <= s_.max_scale))
          r.refusal = AccRefusal::Implausible;
      if (r.refusal == AccRefusal::None && !(r.residual_after_m_s2 <= s_.max_residual_m_s2))
        r.refusal = AccRefusal::ResidualTooLarge;
      w.stage = kDone;
      return 60;
    default:
      w.stage = kDone;
      return 1;
  }
}

}  // namespace calib
