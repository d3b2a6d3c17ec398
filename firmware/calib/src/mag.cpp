// Magnetometer ellipsoid fit (see mag.hpp for the model and the method).
#include "calib/mag.hpp"

#include <cmath>

#include "calib/linalg.hpp"

namespace calib {
namespace {

constexpr int kN = SphereBins::kBins;
constexpr float kMaxAbs_uT = 2000.0f;
constexpr float kRadToDeg = 57.2957795f;
constexpr float kMinSpan_uT = 20.0f;  // min/max box diagonal before points are stored

bool finite3(const V3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }
float norm3(const float* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }
V3 sub(const float* a, const V3& b) { return {{a[0] - b[0], a[1] - b[1], a[2] - b[2]}}; }
std::uint8_t score_byte(float c) { return static_cast<std::uint8_t>(c * 255.0f + 0.5f); }

// Appends text to buf[k..n) (always terminated).
struct Out {
  char* buf;
  std::uint32_t n, k = 0;
  void s(const char* t) {
    for (; *t != '\0' && k + 1 < n; ++t) buf[k++] = *t;
    if (n > 0) buf[k] = '\0';
  }
  void i(long v) {
    char t[24];
    int j = 0;
    const bool neg = v < 0;
    unsigned long u = neg ? static_cast<unsigned long>(-v) : static_cast<unsigned long>(v);
    do {
      t[j++] = static_cast<char>('0' + u % 10);
      u /= 10;
    } while (u != 0 && j < 22);
    if (neg) t[j++] = '-';
    char r[24];
    for (int q = 0; q < j; ++q) r[q] = t[j - 1 - q];
    r[j] = '\0';
    s(r);
  }
  void f(float v, int decimals) {  // fixed-point print without printf (no heap, small)
    if (!std::isfinite(v)) {
      s("nan");
      return;
    }
    long scale = 1;
    for (int q = 0; q < decimals; ++q) scale *= 10;
    const long x = static_cast<long>(std::lround(static_cast<double>(v) * static_cast<double>(scale)));
    if (x < 0) s("-");
    const long ax = x < 0 ? -x : x;
    i(ax / scale);
    if (decimals > 0) {
      s(".");
      long frac = ax % scale;
      for (long d = scale / 10; d > 0; d /= 10) {
        const char c[2] = {static_cast<char>('0' + frac / d), '\0'};
        s(c);
        frac %= d;
      }
    }
  }
};

}  // namespace

const char* to_string(MagRefusal r) {
  switch (r) {
    case MagRefusal::None: return "ok";
    case MagRefusal::TooFewPoints: return "too-few-points";
    case MagRefusal::UnderCovered: return "under-covered";
    case MagRefusal::IllConditioned: return "ill-conditioned";
    case MagRefusal::NotEllipsoid: return "not-an-ellipsoid";
    case MagRefusal::SoftIronTooStrong: return "soft-iron-too-strong";
    case MagRefusal::FieldImplausible: return "field-implausible";
    case MagRefusal::HardIronTooLarge: return "hard-iron-too-large";
    case MagRefusal::ResidualTooLarge: return "residual-too-large";
  }
  return "?";
}

std::uint32_t describe(const MagResult& r, const MagSettings& s, char* buf, std::uint32_t n) {
  Out o{buf, n};
  o.s(to_string(r.refusal));
  switch (r.refusal) {
    case MagRefusal::None:
      o.s(": field ");
      o.f(r.field_uT, 1);
      o.s(" uT, coverage ");
      o.i(std::lround(100.0f * r.coverage));
      o.s("%, residual ");
      o.f(r.residual_before_uT, 2);
      o.s(" -> ");
      o.f(r.residual_after_uT, 2);
      o.s(" uT");
      if (r.dip_points > 0) {
        o.s(", dip ");
        o.f(r.dip_deg, 1);
        o.s(" deg");
      }
      break;
    case MagRefusal::TooFewPoints:
      o.s(": ");
      o.i(r.points);
      o.s(" directions held (need ");
      o.i(s.min_points);
      o.s("); keep turning the board");
      break;
    case MagRefusal::UnderCovered:
      o.s(": ");
      o.i(std::lround(100.0f * r.coverage));
      o.s("% of directions (need ");
      o.i(std::lround(100.0f * s.min_coverage));
      o.s("%)");
      break;
    case MagRefusal::IllConditioned:
      o.s(": condition ");
      o.f(r.condition, 0);
      o.s(" (limit ");
      o.f(s.max_condition, 0);
      o.s(")");
      break;
    case MagRefusal::NotEllipsoid: o.s(": the points do not lie on an ellipsoid"); break;
    case MagRefusal::SoftIronTooStrong:
      o.s(": axis ratio ");
      o.f(r.axis_ratio, 2);
      o.s(" (limit ");
      o.f(s.max_axis_ratio, 2);
      o.s(")");
      break;
    case MagRefusal::FieldImplausible:
      o.s(": field ");
      o.f(r.field_uT, 1);
      o.s(" uT, outside ");
      o.f(s.min_field_uT, 0);
      o.s("-");
      o.f(s.max_field_uT, 0);
      o.s(" uT");
      break;
    case MagRefusal::HardIronTooLarge:
      o.s(": |h| ");
      o.f(norm3(r.hard_iron_uT.v), 1);
      o.s(" uT");
      break;
    case MagRefusal::ResidualTooLarge:
      o.s(": residual ");
      o.f(r.residual_after_uT, 2);
      o.s(" uT of ");
      o.f(r.field_uT, 1);
      o.s(" uT (magnetic disturbance nearby?)");
      break;
  }
  if (r.missing != 0) {
    char t[40];
    direction_list(r.missing, t, sizeof t);
    o.s("; missing ");
    o.s(t);
  }
  return o.k;
}

void MagCalibrator::reset() {
  bins_ = BinSet{};
  for (Point& p : pts_) p = Point{};
  centre_ = V3{};
  lo_ = {{kMaxAbs_uT, kMaxAbs_uT, kMaxAbs_uT}};
  hi_ = {{-kMaxAbs_uT, -kMaxAbs_uT, -kMaxAbs_uT}};
  samples_ = ignored_ = 0;
  new_points_ = 0;
  fitted_centre_ = false;
  for (double& x : sn_) x = 0.0;
  for (double& x : sb_) x = 0.0;
  sum_n_ = 0;
  o_ = V3{};
  rho_ = 0.0f;
  rc_stage_ = kIdle;
  rc_i_ = 0;
  rc_n_ = 0;
  rc_c_ = V3{};
  for (double& x : rc_a_) x = 0.0;
  for (double& x : rc_b_) x = 0.0;
  rc_settled_ = BinSet{};
}

void MagCalibrator::accumulate(const float* m) {
  if (!(rho_ > 0.0f)) return;
  const double x = static_cast<double>(m[0] - o_[0]) / static_cast<double>(rho_),
               y = static_cast<double>(m[1] - o_[1]) / static_cast<double>(rho_),
               z = static_cast<double>(m[2] - o_[2]) / static_cast<double>(rho_);
  const double r2 = x * x + y * y + z * z;
  if (r2 < 0.75 * 0.75 || r2 > 1.25 * 1.25) return;  // gross disturbance or a glitch
  const double phi[9] = {x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z, 2 * x, 2 * y, 2 * z};
  int k = 0;
  for (int i = 0; i < 9; ++i) {
    sb_[i] += phi[i];
    for (int j = i; j < 9; ++j) sn_[k++] += phi[i] * phi[j];
  }
  ++sum_n_;
}

void MagCalibrator::place(const Point& p) {
  float c = 0.0f;
  const V3 d = sub(p.m, centre_);
  if (norm3(d.v) < 1.0f) return;  // at the centre: no direction
  const int b = SphereBins::bin(d, &c);
  Point q = p;
  q.score = score_byte(c);
  if (!bins_.has(b)) {
    pts_[b] = q;
    bins_.set(b);
    ++new_points_;
    if (rc_stage_ == kRebin) rc_settled_.set(b);  // binned about the new centre already
  } else if (rc_stage_ == kRebin && !rc_settled_.has(b)) {
    // The slot still holds a point binned about the old centre, which the re-binning has yet
    // to move: the new sample is not stored (it is in the sums), so no held point is lost.
  } else if (q.score < pts_[b].score) {
    pts_[b] = q;
  }
}

void MagCalibrator::add(const V3& m, const V3* acc) {
  if (!finite3(m) || std::fabs(m[0]) > kMaxAbs_uT || std::fabs(m[1]) > kMaxAbs_uT ||
      std::fabs(m[2]) > kMaxAbs_uT) {
    ++ignored_;
    return;
  }
  ++samples_;
  for (int i = 0; i < 3; ++i) {
    lo_[i] = m[i] < lo_[i] ? m[i] : lo_[i];
    hi_[i] = m[i] > hi_[i] ? m[i] : hi_[i];
  }
  if (!fitted_centre_) {
    // Until a sphere fit is trusted, the centre is the min/max midpoint; and no point is
    // stored before the samples span a real part of the sphere (a board lying still gives a
    // box of noise whose midpoint says nothing about the centre).
    float span2 = 0.0f;
    for (int i = 0; i < 3; ++i) {
      centre_[i] = 0.5f * (lo_[i] + hi_[i]);
      span2 += (hi_[i] - lo_[i]) * (hi_[i] - lo_[i]);
    }
    if (span2 < kMinSpan_uT * kMinSpan_uT) {
      if (rc_stage_ != kIdle) recentre_step(kRecentreItemsPerSample);
      return;
    }
  }
  Point p{};
  for (int i = 0; i < 3; ++i) p.m[i] = m[i];
  if (acc != nullptr && finite3(*acc)) {
    const float an = norm3(acc->v);
    if (an > 1.0f) {
      for (int i = 0; i < 3; ++i) p.a[i] = static_cast<std::int16_t>(std::lround((*acc)[i] / an * 16384.0f));
      // the accelerometer shows "up" only when it measures about g (no linear acceleration)
      p.has_acc = std::fabs(an - 9.80665f) < s_.acc_tolerance_m_s2 ? 1 : 0;
    }
  }
  place(p);
  accumulate(p.m);
  // Until a sphere fit is trusted the points are binned about the min/max midpoint, where
  // different directions can share a bin (and only the most central point stays); a motion
  // passes each direction once, so what is lost then is not seen again. Re-centring every
  // 4th new point shortens that phase (docs/session-notes/s6-hard.md: the coverage against
  // the session's start time); every 16th once the centre is fitted. A re-centring runs in
  // slices, kRecentreItemsPerSample items per sample, from the sample that starts it.
  if (rc_stage_ == kIdle && new_points_ >= (fitted_centre_ ? 16 : 4)) {
    new_points_ = 0;
    rc_stage_ = kSphereSums;
    rc_i_ = 0;
    rc_n_ = 0;
    rc_c_ = centre_;
    for (double& x : rc_a_) x = 0.0;
    for (double& x : rc_b_) x = 0.0;
  }
  if (rc_stage_ != kIdle) recentre_step(kRecentreItemsPerSample);
}

void MagCalibrator::recentre_step(std::uint32_t items) {
  std::uint32_t done = 0;
  while (rc_stage_ != kIdle && done < items) {
    if (rc_stage_ == kSphereSums) {
      // Sphere fit of the stored points about the centre the re-centring started from:
      // |x|² = 2 c·x + k, its normal equations (the upper triangle: a symmetric 4×4).
      if (rc_i_ < kN) {
        const int i = rc_i_++;
        if (!bins_.has(i)) continue;
        const double x[3] = {static_cast<double>(pts_[i].m[0] - rc_c_[0]),
                             static_cast<double>(pts_[i].m[1] - rc_c_[1]),
                             static_cast<double>(pts_[i].m[2] - rc_c_[2])};
        const double rr = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
        const double phi[4] = {2.0 * x[0], 2.0 * x[1], 2.0 * x[2], 1.0};
        int k = 0;
        for (int r = 0; r < 4; ++r) {
          rc_b_[r] += phi[r] * rr;
          for (int c = r; c < 4; ++c) rc_a_[k++] += phi[r] * phi[c];
        }
        ++rc_n_;
        ++done;
        continue;
      }
      done += kRecentreSolveItems;
      recentre_solve();
      continue;
    }
    // kRebin: the points re-binned about the new centre (cycle following: each slot settles
    // once, a collision keeps the more central point), one bin look-up per item.
    if (rc_i_ >= kN) {
      rc_stage_ = kIdle;
      break;
    }
    const int i = rc_i_;
    if (!bins_.has(i) || rc_settled_.has(i)) {
      ++rc_i_;
      continue;
    }
    Point p = pts_[i];
    float c = 0.0f;
    const V3 d = sub(p.m, centre_);
    const int j = SphereBins::bin(d, &c);
    p.score = score_byte(c);
    if (j == i) {
      pts_[i] = p;
      rc_settled_.set(i);
    } else if (!bins_.has(j)) {
      pts_[j] = p;
      bins_.set(j);
      rc_settled_.set(j);
      bins_.w[i >> 5] &= ~(1u << (i & 31));
    } else if (rc_settled_.has(j)) {
      if (p.score < pts_[j].score) pts_[j] = p;
      bins_.w[i >> 5] &= ~(1u << (i & 31));
    } else {
      const Point q = pts_[j];
      pts_[j] = p;
      rc_settled_.set(j);
      pts_[i] = q;
    }
    ++done;
  }
}

void MagCalibrator::recentre_solve() {
  rc_stage_ = kIdle;  // unless the sphere is trusted: then the re-binning follows
  if (rc_n_ < 12) return;
  double a[4][4], b[4], sol[4];
  int k = 0;
  for (int r = 0; r < 4; ++r) {
    b[r] = rc_b_[r];
    for (int c = r; c < 4; ++c) a[r][c] = a[c][r] = rc_a_[k++];
  }
  if (!detail::cholesky_solve<4>(a, b, sol)) return;
  const double r2 = sol[3] + sol[0] * sol[0] + sol[1] * sol[1] + sol[2] * sol[2];
  // Trust the sphere only with a plausible radius and its centre inside the box of samples
  // seen (points from a small patch of the sphere can put the centre anywhere).
  if (!(r2 > 0.25 * static_cast<double>(s_.min_field_uT * s_.min_field_uT))) return;
  for (int i = 0; i < 3; ++i) {
    const double ci = static_cast<double>(rc_c_[i]) + sol[i];
    if (ci < static_cast<double>(lo_[i]) || ci > static_cast<double>(hi_[i])) return;
  }
  for (int i = 0; i < 3; ++i) centre_[i] = rc_c_[i] + static_cast<float>(sol[i]);
  fitted_centre_ = true;
  // The sums' origin: set at the first trusted centre; moved (and the sums restarted) only
  // when the centre has moved by more than 10 % of the radius.
  const float radius = static_cast<float>(std::sqrt(r2));
  float moved2 = 0.0f;
  for (int i = 0; i < 3; ++i) moved2 += (centre_[i] - o_[i]) * (centre_[i] - o_[i]);
  if (!(rho_ > 0.0f) || moved2 > 0.01f * rho_ * rho_) {
    o_ = centre_;
    rho_ = radius;
    for (double& x : sn_) x = 0.0;
    for (double& x : sb_) x = 0.0;
    sum_n_ = 0;
  }
  rc_stage_ = kRebin;
  rc_i_ = 0;
  rc_settled_ = BinSet{};
}

namespace {

using Quad = MagQuad;

enum Stage : std::uint8_t {
  kBegin, kBefore, kRho, kPassZero, kPassRows,
  kSolveCopy, kSolveJacobi, kSolveCond, kSolveChol, kSolve3Start, kSolve3Jacobi, kSolveFinish, kSolveShape,
  kResid, kSortAbs, kDrop, kSums, kSumsCompare,
  kReport, kAfter, kAfterTotals, kDipSort, kDipDev, kDipSort2, kDipSpread, kChecks, kDone,
};

float residual(const Quad& q, const float* m) {
  double t[3];
  for (int i = 0; i < 3; ++i) {
    t[i] = 0.0;
    for (int j = 0; j < 3; ++j) t[i] += q.S[i][j] * (static_cast<double>(m[j]) - q.h[j]);
  }
  return static_cast<float>(std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]) - q.B);
}

// One insertion of an insertion sort (t[0..i) sorted before, t[0..i] after): the medians'
// sorts (n ≤ 80), one element per item.
void insert_one(float* t, int i) {
  const float v = t[i];
  int j = i - 1;
  while (j >= 0 && t[j] > v) {
    t[j + 1] = t[j];
    --j;
  }
  t[j + 1] = v;
}

// The median of sorted t[0..n) (0 for none).
float sorted_median(const float* t, int n) {
  if (n <= 0 || n > kN) return 0.0f;
  return (n % 2 == 1) ? t[n / 2] : 0.5f * (t[n / 2 - 1] + t[n / 2]);
}

// The 3×3 quadric part of a solution p: M = [[p0 p3 p4] [p3 p1 p5] [p4 p5 p2]].
void quadric(const double (&p)[9], double (&M)[3][3]) {
  const double m[3][3] = {{p[0], p[3], p[4]}, {p[3], p[1], p[5]}, {p[4], p[5], p[2]}};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) M[i][j] = m[i][j];
}

}  // namespace

// The fit as a sequence of items, each bounded (at most kMaxFitItem units): the stages of the
// one-shot algorithm (raw norms → scale → normal rows → condition (Jacobi) → Cholesky → 3×3
// eigen-decomposition → residuals → robust sigma → outlier pass → whole-stream sums → the
// calibrated points → dip medians → checks), every loop variable in the workspace. The
// operations and their order are those of the loop-form fit, so the result does not depend on
// how the items are spread over calls.
void MagCalibrator::fit_begin(MagFitWork& w) const { w.stage = kBegin; }

bool MagCalibrator::fit_done(const MagFitWork& w) { return w.stage == kDone; }

bool MagCalibrator::fit_step(MagFitWork& w, std::uint32_t budget) const {
  std::uint32_t spent = 0;
  while (w.stage != kDone) {
    spent += fit_item(w);
    if (spent >= budget) break;
  }
  return w.stage == kDone;
}

MagResult MagCalibrator::fit(MagFitWork& w) const {
  fit_begin(w);
  while (!fit_step(w, 0xFFFFFFFFu)) {
  }
  return w.r;
}

// A solve (of w.q for the binned points, w.qs for the sums) is over with `why`.
void MagCalibrator::fit_solved(MagFitWork& w, MagRefusal why) const {
  MagResult& r = w.r;
  if (w.solving == 0) {
    r.condition = w.q.condition;
    if (why != MagRefusal::None) {
      if (r.refusal == MagRefusal::None) r.refusal = why;
      r.refusals |= 1u << static_cast<unsigned>(why);
      w.stage = kDone;
      return;
    }
    w.k = 0;
    w.na = 0;
    w.stage = kResid;
  } else if (why == MagRefusal::None) {
    w.k = 0;
    w.s1 = w.s2 = 0.0;
    w.stage = kSumsCompare;
  } else {
    w.stage = kReport;
  }
}

std::uint32_t MagCalibrator::fit_item(MagFitWork& w) const {
  MagResult& r = w.r;
  const int n = w.n_pts;
  auto refuse = [&r](MagRefusal why) {
    if (r.refusal == MagRefusal::None) r.refusal = why;
    r.refusals |= 1u << static_cast<unsigned>(why);
  };
  const double c[3] = {static_cast<double>(centre_[0]), static_cast<double>(centre_[1]),
                       static_cast<double>(centre_[2])};
  switch (w.stage) {
    case kBegin: {
      r = MagResult{};
      const int m = bins_.count();
      w.n_pts = static_cast<std::int16_t>(m);
      r.points = static_cast<std::uint16_t>(m);
      r.coverage = bins_.coverage();
      r.missing = bins_.missing(s_.min_cap_share);
      r.refusal = MagRefusal::None;
      if (m < s_.min_points || m < 12) {
        refuse(MagRefusal::TooFewPoints);
        if (r.coverage < s_.min_coverage || r.missing != 0) refuse(MagRefusal::UnderCovered);
        w.stage = kDone;
        return 30;
      }
      w.s1 = w.s2 = 0.0;
      w.k = 0;
      w.stage = kBefore;
      return 30;
    }
    case kBefore: {  // the raw norms (a sphere about zero)
      if (w.k < kN) {  // the bins in order (a bin without a point: a 1-unit item)
        const int b = w.k++;
        if (!bins_.has(b)) return 1;
        const double v = static_cast<double>(norm3(pts_[b].m));
        w.s1 += v;
        w.s2 += v * v;
        return 20;
      }
      const double mean = w.s1 / n, var = w.s2 / n - mean * mean;
      r.residual_before_uT = static_cast<float>(std::sqrt(var > 0.0 ? var : 0.0));
      r.spread_before = mean > 0.0 ? static_cast<float>(std::sqrt(var > 0.0 ? var : 0.0) / mean) : 0.0f;
      w.rho = 0.0;
      w.k = 0;
      w.stage = kRho;
      return 5;
    }
    case kRho: {  // the scale of x = (m − c)/ρ
      if (w.k < kN) {
        const int b = w.k++;
        if (!bins_.has(b)) return 1;
        for (int i = 0; i < 3; ++i) {
          const double d = static_cast<double>(pts_[b].m[i]) - c[i];
          w.rho += d * d;
        }
        return 8;
      }
      w.rho = std::sqrt(w.rho / n);
      if (!(w.rho > 0.1)) {
        refuse(MagRefusal::IllConditioned);
        w.stage = kDone;
        return 5;
      }
      w.inlier = bins_;
      w.q = Quad{};
      w.used = static_cast<std::int16_t>(n);
      w.pass = 0;
      w.stage = kPassZero;
      return 10;
    }
    case kPassZero:
      for (double& x : w.n) x = 0.0;
      for (double& x : w.rhs) x = 0.0;
      w.k = 0;
      w.stage = kPassRows;
      return 10;
    case kPassRows: {  // one point's row of the normal equations
      if (w.k < kN) {
        const int b = w.k++;
        if (!w.inlier.has(b)) return 1;
        const float* m = pts_[b].m;
        const double x = (static_cast<double>(m[0]) - c[0]) / w.rho, y = (static_cast<double>(m[1]) - c[1]) / w.rho,
                     z = (static_cast<double>(m[2]) - c[2]) / w.rho;
        const double phi[9] = {x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z, 2 * x, 2 * y, 2 * z};
        for (int i = 0; i < 9; ++i) {
          w.rhs[i] += phi[i];
          for (int j = i; j < 9; ++j) w.n[detail::tri(j, i)] += phi[i] * phi[j];
        }
        return 140;  // 3 divisions, 9 + 54 products and sums
      }
      w.solving = 0;
      w.stage = kSolveCopy;
      return 1;
    }
    // --- a solve of the normal equations N p = rhs of x = (m − c)/ρ (N packed, factored in place)
    case kSolveCopy:
      for (int i = 0; i < 9; ++i)
        for (int j = 0; j <= i; ++j) w.u.t[i][j] = w.u.t[j][i] = w.n[detail::tri(i, j)];
      detail::jacobi_start<9>(w.jac, nullptr);
      w.stage = kSolveJacobi;
      return 20;
    case kSolveJacobi: {
      const bool testing = w.jac.testing;
      if (detail::jacobi_step<9>(w.jac, w.u.t, nullptr)) w.stage = kSolveCond;
      return testing ? 90 : 220;  // a rotation: 2 square roots, 3 divisions, 108 products
    }
    case kSolveCond: {
      Quad& q = w.solving == 0 ? w.q : w.qs;
      double lo = w.u.t[0][0], hi = w.u.t[0][0];
      for (int i = 0; i < 9; ++i) {
        const double x = w.u.t[i][i];
        lo = x < lo ? x : lo;
        hi = x > hi ? x : hi;
      }
      q.condition = lo > 0.0 ? static_cast<float>(hi / lo) : 3.4e38f;
      if (!(q.condition <= s_.max_condition)) {
        fit_solved(w, MagRefusal::IllConditioned);
        return 5;
      }
      detail::cholesky_start(w.u.sol.chol);  // the Jacobi matrix is done with: u.sol from here
      w.stage = kSolveChol;
      return 5;
    }
    case kSolveChol: {
      MagFitSolve& so = w.u.sol;
      const int st = so.chol.stage, j = so.chol.j;
      if (detail::cholesky_step<9>(so.chol, w.n, w.rhs, so.p)) {
        if (so.chol.stage != 4) fit_solved(w, MagRefusal::IllConditioned);
        else w.stage = kSolve3Start;
      }
      return st == 1 ? static_cast<std::uint32_t>(2 * (j + (8 - j) * (j + 1)) + 10 * (8 - j) + 40) : 170u;
    }
    case kSolve3Start:
      quadric(w.u.sol.p, w.u.sol.m3);
      detail::jacobi_start<3>(w.jac, w.u.sol.rot);
      w.stage = kSolve3Jacobi;
      return 10;
    case kSolve3Jacobi: {
      const bool testing = w.jac.testing;
      MagFitSolve& so = w.u.sol;
      if (detail::jacobi_step<3>(w.jac, so.m3, so.rot)) {
        for (int i = 0; i < 3; ++i) so.lam[i] = so.m3[i][i];
        w.stage = kSolveFinish;
      }
      return testing ? 12 : 190;
    }
    case kSolveFinish: {  // the centre, the axes and the scale of the ellipsoid
      Quad& q = w.solving == 0 ? w.q : w.qs;
      const MagFitSolve& so = w.u.sol;
      const double(&lam)[3] = so.lam;
      const double(&R)[3][3] = so.rot;
      double M[3][3];
      quadric(so.p, M);
      const double v[3] = {so.p[6], so.p[7], so.p[8]};
      if (!(lam[0] > 0.0 && lam[1] > 0.0 && lam[2] > 0.0)) {
        fit_solved(w, MagRefusal::NotEllipsoid);
        return 10;
      }
      double hc[3] = {};  // centre h' = −M⁻¹ v
      for (int k = 0; k < 3; ++k) {
        const double proj = (R[0][k] * v[0] + R[1][k] * v[1] + R[2][k] * v[2]) / lam[k];
        for (int i = 0; i < 3; ++i) hc[i] -= R[i][k] * proj;
      }
      double g = 1.0;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) g += hc[i] * M[i][j] * hc[j];
      if (!(g > 0.0)) {
        fit_solved(w, MagRefusal::NotEllipsoid);
        return 50;
      }
      double la[3], lmin = 1e300, lmax = 0.0, det = 1.0;  // A = M/g = S²/B², det S = 1
      for (int k = 0; k < 3; ++k) {
        la[k] = lam[k] / g;
        lmin = la[k] < lmin ? la[k] : lmin;
        lmax = la[k] > lmax ? la[k] : lmax;
        det *= la[k];
      }
      q.axis_ratio = static_cast<float>(std::sqrt(lmax / lmin));
      MagFitSolve& out = w.u.sol;
      out.bs = std::pow(det, -1.0 / 6.0);
      for (int k = 0; k < 3; ++k) {
        out.sla[k] = std::sqrt(la[k]);  // the same value as taken inside the sums below
        out.hc[k] = hc[k];
      }
      w.stage = kSolveShape;
      return 400;
    }
    case kSolveShape: {  // S = Bs · R diag(√la) Rᵀ, h, B
      Quad& q = w.solving == 0 ? w.q : w.qs;
      const double cs[3] = {static_cast<double>(o_[0]), static_cast<double>(o_[1]), static_cast<double>(o_[2])};
      const double* const cc = w.solving == 0 ? c : cs;
      const double rho = w.solving == 0 ? w.rho : static_cast<double>(rho_);
      const MagFitSolve& so = w.u.sol;
      const double(&R)[3][3] = so.rot;
      const double Bs = so.bs;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          double s = 0.0;
          for (int k = 0; k < 3; ++k) s += R[i][k] * so.sla[k] * R[j][k];
          q.S[i][j] = Bs * s;
        }
      for (int i = 0; i < 3; ++i) q.h[i] = cc[i] + rho * so.hc[i];
      q.B = Bs * rho;
      fit_solved(w, MagRefusal::None);
      return 100;
    }
    // --- the binned passes: residuals, robust sigma, outliers
    case kResid:  // the solve is over: u.pts from here
      if (w.k < kN) {
        const int b = w.k++;
        if (!bins_.has(b)) return 1;
        w.u.pts.e[b] = residual(w.q, pts_[b].m);
        if (w.inlier.has(b)) w.u.pts.s[w.na++] = std::fabs(w.u.pts.e[b]);
        return 70;
      }
      if (w.pass == 1) {
        w.stage = kSums;
        return 1;
      }
      w.k = 1;
      w.stage = kSortAbs;
      return 1;
    case kSortAbs:
      if (w.k < w.na) {
        insert_one(w.u.pts.s, w.k);
        const int i = w.k++;
        return static_cast<std::uint32_t>(i / 2 + 2);
      }
      w.stage = kDrop;
      return 1;
    case kDrop: {
      const MagFitPoints& pt = w.u.pts;
      const float sigma = 1.4826f * sorted_median(pt.s, w.na);
      float lim = s_.outlier_sigmas * sigma;
      const float floor = 0.005f * static_cast<float>(w.q.B);
      lim = lim > floor ? lim : floor;
      int drop = 0;
      for (int b = 0; b < kN; ++b)
        if (bins_.has(b) && std::fabs(pt.e[b]) > lim) ++drop;
      if (drop == 0 || n - drop < s_.min_points || drop * 4 > n) {
        w.stage = kSums;
        return 30;
      }
      w.inlier = BinSet{};
      for (int b = 0; b < kN; ++b)
        if (bins_.has(b) && std::fabs(pt.e[b]) <= lim) w.inlier.set(b);
      w.used = static_cast<std::int16_t>(n - drop);
      w.pass = 1;
      w.stage = kPassZero;
      return 40;
    }
    // --- the whole-stream sums, when they agree with the binned inliers
    case kSums:
      r.sum_samples = sum_n_;
      if (sum_n_ >= static_cast<std::uint32_t>(10 * s_.min_points)) {
        int k = 0;
        for (int i = 0; i < 9; ++i) {
          w.rhs[i] = sb_[i];
          for (int j = i; j < 9; ++j) w.n[detail::tri(j, i)] = sn_[k++];
        }
        w.qs = Quad{};
        w.solving = 1;
        w.stage = kSolveCopy;
      } else {
        w.stage = kReport;
      }
      return 20;
    case kSumsCompare:
      if (w.k < kN) {
        const int b = w.k++;
        if (!w.inlier.has(b)) return 1;
        // the binned residual again (the same as the last pass's: the same w.q; its array
        // shared the solve's scratch)
        const double eb = static_cast<double>(residual(w.q, pts_[b].m)),
                     es = static_cast<double>(residual(w.qs, pts_[b].m));
        w.s1 += eb * eb;
        w.s2 += es * es;
        return 140;
      } else {
        const double rb = std::sqrt(w.s1 / w.used), rs = std::sqrt(w.s2 / w.used);
        if (rs <= 1.5 * rb + 0.2) {
          w.q = w.qs;
          r.from_sums = true;
          w.stage = kReport;
        } else {
          w.stage = kReport;
        }
        return 10;
      }
    // --- after: calibrated norms, coverage in the calibrated frame, dip
    case kReport: {
      const Quad& q = w.q;
      r.points = static_cast<std::uint16_t>(w.used);
      r.outliers = static_cast<std::uint16_t>(n - w.used);
      r.axis_ratio = q.axis_ratio;
      for (int i = 0; i < 3; ++i) {
        r.hard_iron_uT[i] = static_cast<float>(q.h[i]);
        for (int j = 0; j < 3; ++j) r.soft_iron[3 * i + j] = static_cast<float>(q.S[i][j]);
      }
      r.field_uT = static_cast<float>(q.B);
      w.cov = BinSet{};
      w.s1 = w.s2 = w.se = 0.0;
      w.nd = 0;
      w.k = 0;
      w.stage = kAfter;
      return 20;
    }
    case kAfter: {
      if (w.k < kN) {
        const int b = w.k++;
        if (!w.inlier.has(b)) return 1;
        const Quad& q = w.q;
        const Point& pt = pts_[b];
        const float e = residual(q, pt.m);  // the final fit's residual
        V3 qv;
        for (int i = 0; i < 3; ++i) {
          double t = 0.0;
          for (int j = 0; j < 3; ++j) t += q.S[i][j] * (static_cast<double>(pt.m[j]) - q.h[j]);
          qv[i] = static_cast<float>(t);
        }
        const float qn = norm3(qv.v);
        w.cov.set(SphereBins::bin(qv));
        w.s1 += static_cast<double>(qn);
        w.s2 += static_cast<double>(qn) * static_cast<double>(qn);
        w.se += static_cast<double>(e) * static_cast<double>(e);
        if (pt.has_acc != 0 && qn > 0.0f) {
          const float a[3] = {pt.a[0] / 16384.0f, pt.a[1] / 16384.0f, pt.a[2] / 16384.0f};
          const float an = norm3(a);
          float sd = -(qv[0] * a[0] + qv[1] * a[1] + qv[2] * a[2]) / (qn * an);
          sd = sd > 1.0f ? 1.0f : (sd < -1.0f ? -1.0f : sd);
          w.u.pts.s[w.nd++] = std::asin(sd) * kRadToDeg;  // the dips (the |residual| scratch is done)
        }
        return 250;  // a residual, the bin (atan2), the dip (asin)
      }
      w.stage = kAfterTotals;
      return 1;
    }
    case kAfterTotals: {
      const int used = w.used;
      const double mean = w.s1 / used, var = w.s2 / used - mean * mean;
      r.spread_after = mean > 0.0 ? static_cast<float>(std::sqrt(var > 0.0 ? var : 0.0) / mean) : 0.0f;
      r.residual_after_uT = static_cast<float>(std::sqrt(w.se / used));
      r.coverage = w.cov.coverage();
      r.missing = w.cov.missing(s_.min_cap_share);
      if (w.nd > 0) {
        r.dip_points = static_cast<std::uint16_t>(w.nd);
        w.k = 1;
        w.stage = kDipSort;
      } else {
        w.stage = kChecks;
      }
      return 40;
    }
    case kDipSort:
    case kDipSort2:
      if (w.k < w.nd) {
        insert_one(w.u.pts.s, w.k);
        const int i = w.k++;
        return static_cast<std::uint32_t>(i / 2 + 2);
      }
      w.stage = w.stage == kDipSort ? kDipDev : kDipSpread;
      return 1;
    case kDipDev:
      r.dip_deg = sorted_median(w.u.pts.s, w.nd);  // the dips sorted: their spread below is order-free
      for (int k = 0; k < w.nd; ++k) w.u.pts.s[k] = std::fabs(w.u.pts.s[k] - r.dip_deg);
      w.k = 1;
      w.stage = kDipSort2;
      return 20;
    case kDipSpread:
      r.dip_spread_deg = 1.4826f * sorted_median(w.u.pts.s, w.nd);
      w.stage = kChecks;
      return 2;
    case kChecks:
      if (r.coverage < s_.min_coverage || r.missing != 0) refuse(MagRefusal::UnderCovered);
      if (r.axis_ratio > s_.max_axis_ratio) refuse(MagRefusal::SoftIronTooStrong);
      if (!(r.field_uT >= s_.min_field_uT && r.field_uT <= s_.max_field_uT)) refuse(MagRefusal::FieldImplausible);
      if (norm3(r.hard_iron_uT.v) > s_.max_hard_iron_uT) refuse(MagRefusal::HardIronTooLarge);
      if (!(r.residual_after_uT <= s_.max_residual_rel * r.field_uT)) refuse(MagRefusal::ResidualTooLarge);
      // The first failed check in the order of the enum is the one to tell the user.
      if (r.refusals != 0) {
        for (unsigned k = 1; k < 16; ++k)
          if ((r.refusals >> k) & 1u) {
            r.refusal = static_cast<MagRefusal>(k);
            break;
          }
      }
      w.stage = kDone;
      return 10;
    default:
      w.stage = kDone;
      return 1;
  }
}

}  // namespace calib
