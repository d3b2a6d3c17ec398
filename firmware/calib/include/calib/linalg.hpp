// Small dense solvers for the fits (double, fixed size, no allocation): Cholesky solve and
// cyclic Jacobi eigen-decomposition of a symmetric matrix.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

namespace calib::detail {

/// Solves A x = b for symmetric positive definite A (N×N, row-major). False if A is not
/// positive definite (a pivot ≤ tiny · largest diagonal).
template <std::size_t N>
bool cholesky_solve(const double (&a)[N][N], const double (&b)[N], double (&x)[N]) {
  constexpr int n = static_cast<int>(N);
  double l[N][N] = {};
  double dmax = 0.0;
  for (int i = 0; i < n; ++i) dmax = a[i][i] > dmax ? a[i][i] : dmax;
  if (!(dmax > 0.0)) return false;
  for (int j = 0; j < n; ++j) {
    double d = a[j][j];
    for (int k = 0; k < j; ++k) d -= l[j][k] * l[j][k];
    if (!(d > 1e-14 * dmax)) return false;
    l[j][j] = std::sqrt(d);
    for (int i = j + 1; i < n; ++i) {
      double s = a[i][j];
      for (int k = 0; k < j; ++k) s -= l[i][k] * l[j][k];
      l[i][j] = s / l[j][j];
    }
  }
  double y[N];
  for (int i = 0; i < n; ++i) {
    double s = b[i];
    for (int k = 0; k < i; ++k) s -= l[i][k] * y[k];
    y[i] = s / l[i][i];
  }
  for (int i = n - 1; i >= 0; --i) {
    double s = y[i];
    for (int k = i + 1; k < n; ++k) s -= l[k][i] * x[k];
    x[i] = s / l[i][i];
  }
  return true;
}

/// Index of (i, j), j ≤ i, in a packed lower triangle stored row by row.
constexpr int tri(int i, int j) { return i * (i + 1) / 2 + j; }

/// A Cholesky solve of a packed lower triangle (see cholesky_solve_packed) that resumes: each
/// cholesky_step() does one item (the pivot scan, one column of the factor, the forward or the
/// back substitution), so a caller can spread the solve over several calls. Its state needs no
/// initialisation beyond cholesky_start().
template <std::size_t N>
struct CholeskyState {
  std::uint8_t stage;  ///< 0 pivot scan, 1 columns, 2 forward, 3 back, 4 done, 5 failed
  std::uint8_t j;
  double dmax;
  double y[N];
};

template <std::size_t N>
void cholesky_start(CholeskyState<N>& st) {
  st.stage = 0;
  st.j = 0;
  st.dmax = 0.0;
}

/// One item of the solve of A x = b (A packed, factored in place as in cholesky_solve_packed).
/// Returns true once the solve is over: st.stage == 4 solved (x set), 5 not positive definite.
template <std::size_t N>
bool cholesky_step(CholeskyState<N>& st, double (&a)[N * (N + 1) / 2], const double (&b)[N], double (&x)[N]) {
  constexpr int n = static_cast<int>(N);
  switch (st.stage) {
    case 0: {
      double dmax = 0.0;
      for (int i = 0; i < n; ++i) dmax = a[tri(i, i)] > dmax ? a[tri(i, i)] : dmax;
      st.dmax = dmax;
      st.stage = dmax > 0.0 ? 1 : 5;
      return st.stage == 5;
    }
    case 1: {
      const int j = st.j;
      double d = a[tri(j, j)];
      for (int k = 0; k < j; ++k) d -= a[tri(j, k)] * a[tri(j, k)];
      if (!(d > 1e-14 * st.dmax)) {
        st.stage = 5;
        return true;
      }
      a[tri(j, j)] = std::sqrt(d);
      for (int i = j + 1; i < n; ++i) {
        double s = a[tri(i, j)];
        for (int k = 0; k < j; ++k) s -= a[tri(i, k)] * a[tri(j, k)];
        a[tri(i, j)] = s / a[tri(j, j)];
      }
      if (++st.j == n) st.stage = 2;
      return false;
    }
    case 2:
      for (int i = 0; i < n; ++i) {
        double s = b[i];
        for (int k = 0; k < i; ++k) s -= a[tri(i, k)] * st.y[k];
        st.y[i] = s / a[tri(i, i)];
      }
      st.stage = 3;
      return false;
    case 3:
      for (int i = n - 1; i >= 0; --i) {
        double s = st.y[i];
        for (int k = i + 1; k < n; ++k) s -= a[tri(k, i)] * x[k];
        x[i] = s / a[tri(i, i)];
      }
      st.stage = 4;
      return true;
    default:
      return true;
  }
}

/// Solves A x = b for symmetric positive definite A given as its packed lower triangle
/// (N(N+1)/2 doubles, tri()), factored in place: A is replaced by its Cholesky factor L.
/// The same operations in the same order as cholesky_solve (so the same result, bit for bit),
/// without the N×N copy. False if A is not positive definite (see cholesky_solve).
/// It is cholesky_step() run to the end.
template <std::size_t N>
bool cholesky_solve_packed(double (&a)[N * (N + 1) / 2], const double (&b)[N], double (&x)[N]) {
  CholeskyState<N> st;
  cholesky_start(st);
  while (!cholesky_step(st, a, b, x)) {
  }
  return st.stage == 4;
}

/// A cyclic Jacobi eigen-decomposition that resumes: each jacobi_step() does one item, the
/// convergence test at the start of a sweep or one rotation (p, q).
struct JacobiState {
  std::uint8_t sweep, p, q;
  bool testing;  ///< the next item is a sweep's convergence test
};

/// v (may be nullptr) becomes the identity.
template <std::size_t N>
void jacobi_start(JacobiState& st, double (*v)[N]) {
  st.sweep = 0;
  st.p = 0;
  st.q = 1;
  st.testing = true;
  if (v != nullptr)
    for (std::size_t i = 0; i < N; ++i)
      for (std::size_t j = 0; j < N; ++j) v[i][j] = i == j ? 1.0 : 0.0;
}

/// One item of the decomposition of symmetric a (destroyed; its diagonal ends as the
/// eigenvalues, v's columns as the eigenvectors). Returns true when it is over (converged, or
/// 30 sweeps). The same operations in the same order as the loop of jacobi_eigen.
template <std::size_t N>
bool jacobi_step(JacobiState& st, double (&a)[N][N], double (*v)[N]) {
  constexpr int n = static_cast<int>(N);
  if (st.testing) {
    if (st.sweep >= 30) return true;
    double off = 0.0, diag = 0.0;
    for (int i = 0; i < n; ++i) {
      diag += a[i][i] * a[i][i];
      for (int j = i + 1; j < n; ++j) off += a[i][j] * a[i][j];
    }
    if (off <= 1e-30 * diag) return true;
    st.testing = false;
    st.p = 0;
    st.q = 1;
    return false;
  }
  const int p = st.p, q = st.q;
  if (a[p][q] != 0.0) {
    const double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
    const double t = (theta >= 0.0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
    const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
    for (int k = 0; k < n; ++k) {  // columns p, q
      const double akp = a[k][p], akq = a[k][q];
      a[k][p] = c * akp - s * akq;
      a[k][q] = s * akp + c * akq;
    }
    for (int k = 0; k < n; ++k) {  // rows p, q
      const double apk = a[p][k], aqk = a[q][k];
      a[p][k] = c * apk - s * aqk;
      a[q][k] = s * apk + c * aqk;
    }
    for (int k = 0; v != nullptr && k < n; ++k) {
      const double vkp = v[k][p], vkq = v[k][q];
      v[k][p] = c * vkp - s * vkq;
      v[k][q] = s * vkp + c * vkq;
    }
  }
  if (q + 1 < n) {
    st.q = static_cast<std::uint8_t>(q + 1);
  } else if (p + 2 < n) {
    st.p = static_cast<std::uint8_t>(p + 1);
    st.q = static_cast<std::uint8_t>(p + 2);
  } else {
    ++st.sweep;
    st.testing = true;
  }
  return false;
}

/// Eigenvalues (w) and eigenvectors (columns of v) of symmetric a (destroyed). Bounded:
/// at most 30 sweeps. jacobi_step() run to the end.
/// v may be nullptr: the eigenvalues only (the same values; the rotations of v do not feed a).
template <std::size_t N>
void jacobi_eigen(double (&a)[N][N], double (&w)[N], double (*v)[N]) {
  JacobiState st;
  jacobi_start<N>(st, v);
  while (!jacobi_step<N>(st, a, v)) {
  }
  for (std::size_t i = 0; i < N; ++i) w[i] = a[i][i];
}

}  // namespace calib::detail
