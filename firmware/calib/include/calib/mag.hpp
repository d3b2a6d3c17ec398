// Magnetometer hard- and soft-iron calibration: an ellipsoid fit over a bounded point set.
//
// Model (stated once, used everywhere): m_cal = S · (m_raw − h), h the hard iron in µT, S a
// symmetric 3×3 soft-iron matrix normalised to det S = 1 (the fit cannot tell a scale of S
// from a scale of the field, so the field keeps the chip's geometric-mean sensitivity).
//
// Memory: the calibrator keeps at most one point per equal-area direction bin (80 bins, see
// sphere_bins.hpp), never the stream: sizeof(MagCalibrator) is fixed (about 1.7 KiB). A new
// sample replaces a bin's point when it lies nearer that bin's centre. The bins are taken
// about a running centre (min/max midpoint first, then a sphere fit of the stored points, the
// points re-binned), so coverage() is meaningful while the user turns the board.
// fit() solves the 9-parameter algebraic ellipsoid (double precision, normal equations of
// centred, scaled points), rejects outlying points (residual beyond 4 robust sigmas) and
// refits once, then recomputes coverage in the calibrated frame and checks the result.
// Beside the bins, the calibrator sums the same normal equations over every sample (about a
// centre frozen at the first trusted sphere fit, samples whose radius is off by more than 25 %
// left out): 54 doubles. The algebraic fit is exactly affine-equivariant, so the sums give a
// calibration as precise as the whole stream; fit() uses them when their ellipsoid agrees
// with the binned points (RMS residual on the inlier points at most 1.5× the bins' own + 0.2 µT),
// else the binned fit (a disturbance in the stream cannot be taken out of the sums).
#pragma once

#include <cstdint>

#include "calib/linalg.hpp"
#include "calib/sphere_bins.hpp"
#include "calib/vec.hpp"

namespace calib {

enum class MagRefusal : std::uint8_t {
  None = 0,
  TooFewPoints,     ///< fewer stored points than min_points
  UnderCovered,     ///< coverage below min_coverage, or a direction's cap not visited
  IllConditioned,   ///< the normal equations are (near) singular
  NotEllipsoid,     ///< the fitted quadric is not an ellipsoid
  SoftIronTooStrong,///< axis ratio of the fitted ellipsoid above max_axis_ratio
  FieldImplausible, ///< fitted field norm outside [min_field_uT, max_field_uT]
  HardIronTooLarge, ///< |h| above max_hard_iron_uT
  ResidualTooLarge, ///< RMS residual after calibration above max_residual_rel · field
};
[[nodiscard]] const char* to_string(MagRefusal r);

struct MagSettings {
  int min_points = 40;
  float min_coverage = 0.75f;          ///< share of the 80 bins visited (calibrated frame)
  float min_cap_share = 0.5f;          ///< each ±x/±y/±z 45° cap at least this share visited
  float max_condition = 1e7f;          ///< of the scaled 9×9 normal matrix
  float max_axis_ratio = 1.5f;         ///< longest / shortest ellipsoid axis
  float min_field_uT = 15.0f;
  float max_field_uT = 100.0f;
  float max_hard_iron_uT = 500.0f;
  float max_residual_rel = 0.03f;      ///< RMS(|m_cal| − B) / B
  float outlier_sigmas = 4.0f;         ///< robust sigmas beyond which a point is dropped
  float acc_tolerance_m_s2 = 1.5f;     ///< |a| within g ± this: the accelerometer shows "up" (dip)
};

struct MagResult {
  MagRefusal refusal = MagRefusal::TooFewPoints;  ///< the first check that failed (None: usable)
  std::uint32_t refusals = 0;   ///< every check that failed: bit (1 << MagRefusal)
  V3 hard_iron_uT;
  float soft_iron[9] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f};  ///< row-major
  float field_uT = 0.0f;        ///< fitted field norm B
  float coverage = 0.0f;        ///< share of bins visited by calibrated directions
  std::uint32_t missing = 0;    ///< Direction mask of caps not covered
  float residual_before_uT = 0.0f;  ///< RMS(|m_raw| − mean |m_raw|)
  float residual_after_uT = 0.0f;   ///< RMS(|m_cal| − B)
  float spread_before = 0.0f;   ///< std(|m|)/mean(|m|) before (relative)
  float spread_after = 0.0f;    ///< the same after calibration
  float dip_deg = 0.0f;         ///< median dip of the calibrated field below the horizontal
  float dip_spread_deg = 0.0f;  ///< 1.4826 · median |dip − median dip|
  std::uint16_t dip_points = 0; ///< points with a usable accelerometer (0: no dip)
  float condition = 0.0f;       ///< of the scaled normal matrix
  float axis_ratio = 0.0f;
  std::uint16_t points = 0;     ///< points used in the final fit
  std::uint16_t outliers = 0;   ///< points dropped as outliers
  /// Whether the parameters come from the whole-stream sums (precise; checked against the
  /// binned points) or from the binned points alone (when the sums disagree with them).
  bool from_sums = false;
  std::uint32_t sum_samples = 0; ///< samples in the sums

  [[nodiscard]] bool ok() const { return refusal == MagRefusal::None; }
};

/// One line for the user: "ok" or the reason, with the figures and the missing directions,
/// e.g. "under-covered: 52% of directions (need 75%); missing +z, -x". Returns the length.
std::uint32_t describe(const MagResult& r, const MagSettings& s, char* buf, std::uint32_t n);

/// An ellipsoid |S (m − h)| = B, det S = 1, in the original units: what one solve of the
/// fit gives (an intermediate of MagFitWork).
struct MagQuad {
  double h[3] = {0, 0, 0}, S[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, B = 0.0;
  float condition = 0.0f, axis_ratio = 0.0f;
};

/// Scratch of the fit that no two stages need at once (MagFitWork::u): the Jacobi matrix of a
/// solve's condition number; then the rest of that solve; then the points' residuals.
struct MagFitSolve {
  detail::CholeskyState<9> chol;
  double p[9];                         ///< the solution
  double m3[3][3], lam[3], rot[3][3];  ///< its 3×3 eigen-decomposition
  double hc[3], sla[3], bs;            ///< the ellipsoid's centre, √ of its axes' scales, B
};
struct MagFitPoints {
  float e[SphereBins::kBins];  ///< residual per bin's point
  float s[SphereBins::kBins];  ///< |residual| for the robust sigma, then the dips
};
union MagFitScratch {
  double t[9][9];
  MagFitSolve sol;
  MagFitPoints pts;
};

/// The fit's temporaries and its state, kept off the stack: the caller owns one (the node
/// keeps it beside its calibration session, the host tools on their stack). Contents need no
/// initialisation (fit_begin() sets what the fit reads).
struct MagFitWork {
  double n[45];          ///< normal matrix, packed lower triangle (factored in place)
  double rhs[9];
  MagFitScratch u;
  MagResult r;           ///< the result, complete once fit_step() returned true
  MagQuad q, qs;         ///< the binned fit's ellipsoid, the whole-stream sums' one
  double rho, s1, s2, se;
  BinSet inlier;         ///< the bins whose point is in the fit
  BinSet cov;
  detail::JacobiState jac;
  float lim;
  std::int16_t n_pts, used, na, nd, k;
  std::uint8_t stage, pass, solving;
};

class MagCalibrator {
 public:
  explicit MagCalibrator(const MagSettings& s = {}) : s_(s) { reset(); }
  void reset();

  /// One magnetometer sample (µT, already mounting-aligned) and, optionally, the accelerometer
  /// at that instant (m/s²; nullptr when absent) for the dip. Non-finite or absurd (> 2 mT)
  /// samples are counted and ignored. Bounded work: one bin look-up, the sums' row, and at most
  /// kRecentreItemsPerSample items of a re-centring. Every 16th new point (every 4th until a
  /// sphere fit is trusted) starts one: a sphere fit over the stored points (80 at most; an
  /// item per point, the solve kRecentreSolveItems), then the points re-binned about the new
  /// centre (an item per bin look-up). It goes on over the next samples; meanwhile a sample
  /// whose bin still holds a point waiting to move is not stored (it still goes into the
  /// sums). fit() takes the points as they are held, a re-centring under way or not.
  void add(const V3& m_uT, const V3* acc_m_s2 = nullptr);
  static constexpr std::uint32_t kRecentreItemsPerSample = 2;
  static constexpr std::uint32_t kRecentreSolveItems = 2;
  /// A re-centring is under way (its slices run in the next add() calls).
  [[nodiscard]] bool recentring() const { return rc_stage_ != kIdle; }

  /// Running coverage about the running centre (for progress displays).
  [[nodiscard]] float coverage() const { return bins_.coverage(); }
  [[nodiscard]] std::uint32_t missing() const { return bins_.missing(s_.min_cap_share); }
  [[nodiscard]] int points() const { return bins_.count(); }
  [[nodiscard]] std::uint32_t samples() const { return samples_; }
  [[nodiscard]] std::uint32_t ignored() const { return ignored_; }
  [[nodiscard]] V3 running_centre() const { return centre_; }

  /// The fit over the stored points (does not change the calibrator). Its temporaries are in
  /// `work`; fit() with no argument puts one on the stack (host tools). It is fit_begin() and
  /// fit_step() run to the end.
  [[nodiscard]] MagResult fit(MagFitWork& work) const;
  /// The same fit in slices, for a caller that must keep its own loop going (the node: one
  /// slice per sample). fit_begin() starts it; each fit_step() does items of the fit until
  /// their cost reaches `budget` (at least one item; units: 1 per double-precision product
  /// or sum, 10 per division, 40 per square root or other function; the largest item
  /// kMaxFitItem) and returns true once the fit is over, its result then in work.r. The
  /// calibrator must not change between fit_begin() and the end. The result is the same, bit
  /// for bit, whatever the budgets.
  static constexpr std::uint32_t kMaxFitItem = 400;
  void fit_begin(MagFitWork& work) const;
  bool fit_step(MagFitWork& work, std::uint32_t budget) const;
  [[nodiscard]] static bool fit_done(const MagFitWork& work);
  [[nodiscard]] MagResult fit() const {
    MagFitWork work;
    return fit(work);
  }

  [[nodiscard]] const MagSettings& settings() const { return s_; }

  struct Point {
    float m[3];
    std::int16_t a[3];     ///< accelerometer direction, Q14 (valid when has_acc)
    std::uint8_t score;    ///< centrality in the bin, 0 (centre) .. 255 (edge)
    std::uint8_t has_acc;
  };
  /// The bins visited, and the point kept for bin b (meaningful where bins().has(b)): what a
  /// progress display draws (marg-recv's calibration panel).
  [[nodiscard]] const BinSet& bins() const { return bins_; }
  [[nodiscard]] const Point& point(int b) const { return pts_[b]; }

 private:
  void recentre_step(std::uint32_t items);
  void recentre_solve();
  void accumulate(const float* m);
  void place(const Point& p);
  std::uint32_t fit_item(MagFitWork& w) const;
  void fit_solved(MagFitWork& w, MagRefusal why) const;

  MagSettings s_;
  Point pts_[SphereBins::kBins];
  BinSet bins_;
  V3 centre_;
  V3 lo_, hi_;
  std::uint32_t samples_ = 0;
  std::uint32_t ignored_ = 0;
  std::uint16_t new_points_ = 0;
  bool fitted_centre_ = false;
  // whole-stream normal equations about origin o_ (scaled by rho_), upper triangle
  double sn_[45] = {}, sb_[9] = {};
  std::uint32_t sum_n_ = 0;
  V3 o_;
  float rho_ = 0.0f;
  // the re-centring under way: its stage, next bin, points summed, starting centre, the sphere
  // fit's normal equations (upper triangle), the slots the re-binning has settled
  enum : std::uint8_t { kIdle, kSphereSums, kRebin };
  std::uint8_t rc_stage_ = kIdle;
  std::uint8_t rc_i_ = 0;
  std::int16_t rc_n_ = 0;
  V3 rc_c_;
  double rc_a_[10] = {}, rc_b_[4] = {};
  BinSet rc_settled_;
};

}  // namespace calib
