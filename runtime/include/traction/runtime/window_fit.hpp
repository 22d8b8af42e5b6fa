#pragma once
// Multi-point curve identification: which curve of the family, and which rho_e, explain
// a window of recent estimates best (beyond the paper, which looks the curve up from one
// point; docs/method.md section 8, "purely online curve fitting from several points").
//
// Model. Each window point j holds the estimator's slip s_j, its bias-free net traction
// ratio y_j = kappa_j + rho_e,j and its rho_e,j. By eqs. (13)-(15) y = sum mu F_z / (m g)
// comes from the drive torques and wheel accelerations alone, while rho_e (14) is the
// only estimate that involves the draft and the vehicle's acceleration; the two are two
// measurement channels with separate errors:
//
//   y_j     = f(k, s_j) + e_j,        f(k, s) = kappa'(s; q(k))   (family.hpp)
//   rho_e,j = rho_e     + u_j
//
// and the least-squares problem  min over k in [1, n], rho_e of
// sum_j (y_j - f(k, s_j))^2 + sum_j (rho_e,j - rho_e)^2  separates: rho_e is eliminated in
// closed form (the mean of its channel), and k is a 1-D problem,
//
//   S(k) = sum_j (f(k, s_j) - y_j)^2,   g(k) = S'(k) / 2 = sum_j (f(k, s_j) - y_j) f_k(k, s_j),
//
// solved for g(k) = 0 by the bracketed Newton method of the look-up
// (bracketed_newton.hpp) on [1, n] with the Gauss-Newton slope sum_j f_k^2 > 0 (f rises
// with k on a checked family), so it converges quadratically for small residuals and
// never leaves the bracket. g(1) >= 0 means S rises from the worst curve on: the points
// lie below the family (kBelowFamily, the multi-point UPD_CON = 0); g(n) <= 0 likewise
// above (kAboveFamily). S is unimodal when f is affine in k between the points' slips,
// which the calibrated families nearly are; the tests compare with a dense grid over k.
// The curve kappa(s) = f(k, s) - rho_e then has the family's shape through the window.
//
// Which points count. Points at slips where the family is too narrow to tell curves
// apart (spread(s) < min_spread, the look-up's kSlipTooSmall) carry no information on k
// and are left out of the k fit (they still count for rho_e).
//
// Outlier rejection, one pass per channel, bounded. After a first fit k0 (clamped to
// [1, n] if it lies beyond), the residuals r_j = y_j - f(k0, s_j) get the robust scale
//
//   sigma = max(1.4826 median_j |r_j|, scale_floor)
//
// (1.4826 MAD is the standard deviation for Gaussian errors; the floor keeps noise-free
// data from losing points to rounding), every point with |r_j| > c sigma is dropped
// (c = outlier_threshold, default 3), and k is fitted again on the rest. rho_e: the same
// with the residuals from the channel's median. A transient caught in the window (the
// estimator's filters lag a soil step by ~0.1 s), a sensor glitch, or a point from the
// previous soil is thus dropped rather than averaged in. Fewer than min_points points
// left in the k fit after rejection: kTooFewPoints.
//
// Fit quality, for the supervisor's re-planning: rms, the RMS residual of the k fit's
// inliers; standard errors of k (rms / sqrt(sum f_k^2), Gauss-Newton), of rho_e (the
// channel's sample standard deviation / sqrt(m)), and kappa_error, the standard error of
// the fitted kappa(s) averaged over the window's slips (delta method, the two channels
// independent). curve_gap() measures how far another curve lies from the window's.
// Figures that overflow (a family or points so outsized that the squares leave the
// type's range) give kNotFinite rather than an infinite figure.
// (Consecutive estimates are correlated through the estimator's filters, so these
// errors are optimistic by about sqrt(correlation length / point spacing).)
//
// Cost: 2 m family evaluations (two exp calls each) for the ends, about 6 m per Newton
// solve, m per residual pass; about 16 m in all, ~500 exp calls for m = 16. No heap;
// scratch arrays of N values on the stack (about 30 N bytes in float).
//
// Example (N = 16 points, oldest dropped first):
//   traction::runtime::PointWindow<float, 16> window;
//   window.push({est.slip, est.kappa + est.rho_e, est.rho_e});   // after check_point()
//   const auto fit = traction::runtime::fit_window(family, window);
//   if (fit.ok()) use(fit.index, fit.params, fit.rho_e);

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "traction/runtime/bracketed_newton.hpp"
#include "traction/runtime/family.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/status.hpp"

namespace traction::runtime {

// Largest window: keeps the scratch arrays on a controller's stack small (64 points of
// double take 512 B per array) and the bounded loops short.
inline constexpr int kMaxWindowPoints = 64;
// Fewest points a fit accepts at all: k and its residual scale need a few.
inline constexpr int kMinWindowPoints = 3;
// 1.4826 median |r| estimates the standard deviation of Gaussian errors.
inline constexpr double kMadToSigma = 1.4826;

// One estimate in the window.
template <typename T>
struct WindowPoint {
  T slip;         // s in [0, s1]
  T kappa_prime;  // y = kappa + rho_e, in [-kMaxAbsKappa, kMaxAbsKappa + kMaxRho]
  T rho_e;        // in [0, kMaxRho]
};

// kOk when the point is finite and in range for a family whose slip range is [0, s1].
template <typename T>
Status check_point(const WindowPoint<T>& p, T s1) noexcept {
  if (!detail::finite(p.slip) || !detail::finite(p.kappa_prime) || !detail::finite(p.rho_e))
    return Status::kNotFinite;
  if (!detail::in_range(p.slip, T(0), s1) ||
      !detail::in_range(p.kappa_prime, T(-kMaxAbsKappa), T(kMaxAbsKappa + kMaxRho)) ||
      !detail::in_range(p.rho_e, T(0), T(kMaxRho)))
    return Status::kOutOfRange;
  return Status::kOk;
}

// A fixed ring of the N most recent points. Trivially copyable, constant-initialisable.
template <typename T, int N>
struct PointWindow {
  static_assert(std::is_floating_point_v<T>, "a PointWindow holds float or double");
  static_assert(N >= 1 && N <= kMaxWindowPoints, "window size must be in [1, kMaxWindowPoints]");

  WindowPoint<T> points[N] = {};
  std::uint8_t head = 0;   // slot the next point goes to
  std::uint8_t count = 0;  // points held, <= N

  static constexpr int capacity() noexcept { return N; }
  constexpr int size() const noexcept { return count; }
  constexpr bool full() const noexcept { return count == N; }
  // The i-th point held, in slot order (i in [0, size())); the fit does not need the age.
  constexpr const WindowPoint<T>& operator[](int i) const noexcept { return points[i]; }
  // Replaces the oldest point once full. The caller checks the point (check_point).
  constexpr void push(const WindowPoint<T>& p) noexcept {
    points[head] = p;
    head = static_cast<std::uint8_t>(head + 1 == N ? 0 : head + 1);
    if (count < N) ++count;
  }
  constexpr void clear() noexcept { head = count = 0; }
};

template <typename T>
struct WindowFitOptions {
  T outlier_threshold = T(3);  // c: drop |residual| > c sigma; in [1, 100]
  T scale_floor = T(1e-3);     // smallest robust scale, in kappa; in (0, 1]
  int min_points = 8;          // fewest k-fit points after rejection; [kMinWindowPoints, kMaxWindowPoints]
};

template <typename T>
Status check_window_fit_options(const WindowFitOptions<T>& o) noexcept {
  if (!detail::finite(o.outlier_threshold) || !detail::finite(o.scale_floor)) return Status::kNotFinite;
  if (!detail::in_range(o.outlier_threshold, T(1), T(100)) || !(o.scale_floor > T(0) && o.scale_floor <= T(1)) ||
      o.min_points < kMinWindowPoints || o.min_points > kMaxWindowPoints)
    return Status::kOutOfRange;
  return Status::kOk;
}

template <typename T>
struct WindowFit {
  Status status = Status::kInvalidFamily;
  T index = T(0);           // k in [1, n]; 0 unless kOk
  CurveParams<T> params{};  // q(k); 0 unless kOk
  T rho_e = T(0);           // mean of the rho_e channel's inliers; 0 unless kOk
  T rms = T(0);             // RMS residual in kappa' of the k fit's inliers
  T index_error = T(0);     // standard error of k
  T rho_e_error = T(0);     // standard error of rho_e
  T kappa_error = T(0);     // standard error of the fitted kappa(s), RMS over the points' slips
  int used = 0;             // points in the final k fit
  int rejected = 0;         // outliers dropped, both channels
  int evaluations = 0;      // family evaluations (two exp calls each)

  bool ok() const noexcept { return status == Status::kOk; }
};

namespace detail {

inline int count_used(const bool* use, int n) noexcept {
  int m = 0;
  for (int j = 0; j < n; ++j) m += use[j] ? 1 : 0;
  return m;
}

// Median of m values, sorting them in place (insertion sort: m <= kMaxWindowPoints).
template <typename T>
T median_in_place(T* x, int m) noexcept {
  for (int i = 1; i < m; ++i) {
    const T v = x[i];
    int j = i - 1;
    for (; j >= 0 && x[j] > v; --j) x[j + 1] = x[j];
    x[j + 1] = v;
  }
  return m % 2 == 1 ? x[m / 2] : (x[m / 2 - 1] + x[m / 2]) / T(2);
}

// Robust scale of residuals r about `center`, floored. n <= N.
template <int N, typename T>
T robust_scale(const T* r, const bool* use, int n, T center, T floor) noexcept {
  T abs_dev[N] = {};
  int m = 0;
  using std::fabs;
  for (int j = 0; j < n; ++j)
    if (use[j]) abs_dev[m++] = fabs(r[j] - center);
  const T sigma = m > 0 ? T(kMadToSigma) * median_in_place(abs_dev, m) : T(0);
  return sigma > floor ? sigma : floor;
}

// The LS index over the points marked in `use`, given f and f_k at both ends per point.
// kOk with k inside, or kBelowFamily / kAboveFamily with k at the end it is clamped to.
template <typename T, int N, unsigned Terms>
Status fit_index(const Family<T, Terms>& family, const PointWindow<T, N>& w, const bool* use,
                 const FamilyValue<T>* at_first, const FamilyValue<T>* at_last, T& k,
                 int& evaluations) noexcept {
  using std::fabs;
  RootValue<T> lo_v{T(0), T(0)}, hi_v{T(0), T(0)};
  T scale = T(0);  // sum |f_k| (1 + |y|): the size of g's terms, for its rounding level
  for (int j = 0; j < w.size(); ++j) {
    if (!use[j]) continue;
    const T y = w[j].kappa_prime;
    lo_v.g += (at_first[j].kappa_prime - y) * at_first[j].d_dk;
    lo_v.slope += at_first[j].d_dk * at_first[j].d_dk;
    hi_v.g += (at_last[j].kappa_prime - y) * at_last[j].d_dk;
    hi_v.slope += at_last[j].d_dk * at_last[j].d_dk;
    const T size_lo = fabs(at_first[j].d_dk) * (T(1) + fabs(y));
    const T size_hi = fabs(at_last[j].d_dk) * (T(1) + fabs(y));
    scale += size_lo > size_hi ? size_lo : size_hi;
  }
  const T n = T(family.size());
  if (lo_v.g >= T(0)) {
    k = T(1);
    return lo_v.g == T(0) ? Status::kOk : Status::kBelowFamily;
  }
  if (hi_v.g <= T(0)) {
    k = n;
    return hi_v.g == T(0) ? Status::kOk : Status::kAboveFamily;
  }
  const auto g = [&](T x) noexcept {
    RootValue<T> v{T(0), T(0)};
    for (int j = 0; j < w.size(); ++j) {
      if (!use[j]) continue;
      const FamilyValue<T> f = family.value(x, w[j].slip);
      v.g += (f.kappa_prime - w[j].kappa_prime) * f.d_dk;
      v.slope += f.d_dk * f.d_dk;
    }
    return v;
  };
  // Each evaluation of g costs one family evaluation per used point.
  int calls = 0;
  T lo = T(1);
  T hi = n;
  const T noise = T(4) * std::numeric_limits<T>::epsilon() * scale;
  const Status st = bracketed_newton(g, lo, hi, secant_tangent_start(lo, hi, lo_v, hi_v),
                                     index_tolerance<T>(family.size()), noise, kMaxLookupIterations, calls);
  evaluations += calls * count_used(use, w.size());
  k = lo + (hi - lo) / T(2);
  return st;
}

// Residuals y_j - f(k, s_j) of the points marked in `use` (others: 0), and sum f_k^2.
template <typename T, int N, unsigned Terms>
T index_residuals(const Family<T, Terms>& family, const PointWindow<T, N>& w, const bool* use, T k, T* r,
                  int& evaluations) noexcept {
  T sum_fk2 = T(0);
  for (int j = 0; j < w.size(); ++j) {
    r[j] = T(0);
    if (!use[j]) continue;
    const FamilyValue<T> f = family.value(k, w[j].slip);
    ++evaluations;
    r[j] = w[j].kappa_prime - f.kappa_prime;
    sum_fk2 += f.d_dk * f.d_dk;
  }
  return sum_fk2;
}

// Marks |r_j - center| > c sigma as not used; returns how many it dropped. n <= N.
template <int N, typename T>
int reject(const T* r, bool* use, int n, T center, T c, T floor) noexcept {
  using std::fabs;
  const T limit = c * robust_scale<N>(r, use, n, center, floor);
  int dropped = 0;
  for (int j = 0; j < n; ++j) {
    if (use[j] && fabs(r[j] - center) > limit) {
      use[j] = false;
      ++dropped;
    }
  }
  return dropped;
}

}  // namespace detail

// The family curve and rho_e that fit the window best (see the top of this file).
// Checks, in this order: family (kInvalidFamily), options (kNotFinite / kOutOfRange),
// every point (kNotFinite / kOutOfRange), fewer than min_points points (kTooFewPoints),
// fewer than min_points at slips the family resolves (kSlipTooSmall), the fit (kBelowFamily / kAboveFamily / kNotConverged),
// fewer than min_points left after rejection (kTooFewPoints).
template <typename T, int N, unsigned Terms>
WindowFit<T> fit_window(const Family<T, Terms>& family, const PointWindow<T, N>& w,
                        const WindowFitOptions<T>& opt = {}) noexcept {
  using std::sqrt;
  WindowFit<T> out{};
  if (!family.ok()) return out;
  out.status = check_window_fit_options(opt);
  if (out.status != Status::kOk) return out;
  const int n = w.size();
  for (int j = 0; j < n; ++j) {
    out.status = check_point(w[j], family.slip_max());
    if (out.status != Status::kOk) return out;
  }

  if (n < opt.min_points) {
    out.status = Status::kTooFewPoints;
    return out;
  }
  // Zeroed: only the first n entries are used, which the compiler cannot see.
  bool use[N] = {};
  FamilyValue<T> at_first[N] = {}, at_last[N] = {};
  for (int j = 0; j < n; ++j) {
    at_first[j] = family.value(T(1), w[j].slip);
    at_last[j] = family.value(T(family.size()), w[j].slip);
    use[j] = at_last[j].kappa_prime - at_first[j].kappa_prime >= family.min_spread();
  }
  out.evaluations = 2 * n;
  if (detail::count_used(use, n) < opt.min_points) {
    out.status = Status::kSlipTooSmall;
    return out;
  }

  // First fit, one rejection pass, final fit.
  T k = T(0);
  T r[N] = {};
  detail::fit_index(family, w, use, at_first, at_last, k, out.evaluations);  // k clamped if beyond
  detail::index_residuals(family, w, use, k, r, out.evaluations);
  int dropped = detail::reject<N>(r, use, n, T(0), opt.outlier_threshold, opt.scale_floor);
  out.rejected = dropped;
  out.used = detail::count_used(use, n);
  if (out.used < opt.min_points) {
    out.status = Status::kTooFewPoints;
    return out;
  }
  out.status = detail::fit_index(family, w, use, at_first, at_last, k, out.evaluations);
  if (out.status != Status::kOk) return out;
  const T sum_fk2 = detail::index_residuals(family, w, use, k, r, out.evaluations);

  // rho_e: median, one rejection pass about it, mean of the rest.
  T rho[N] = {};
  bool use_rho[N] = {};
  for (int j = 0; j < n; ++j) {
    rho[j] = w[j].rho_e;
    use_rho[j] = true;
  }
  T sorted[N] = {};
  for (int j = 0; j < n; ++j) sorted[j] = rho[j];
  const T rho_median = detail::median_in_place(sorted, n);
  dropped = detail::reject<N>(rho, use_rho, n, rho_median, opt.outlier_threshold, opt.scale_floor);
  out.rejected += dropped;
  const int m_rho = n - dropped;  // >= 1: the median's neighbours are never dropped
  T rho_sum = T(0);
  for (int j = 0; j < n; ++j)
    if (use_rho[j]) rho_sum += rho[j];
  const T rho_mean = rho_sum / T(m_rho);
  T rho_ss = T(0);
  for (int j = 0; j < n; ++j)
    if (use_rho[j]) rho_ss += (rho[j] - rho_mean) * (rho[j] - rho_mean);

  T ss = T(0);
  for (int j = 0; j < n; ++j) ss += r[j] * r[j];  // r is 0 where not used
  const T m = T(out.used);
  out.index = k;
  out.params = family.params_at(k);
  out.rho_e = rho_mean;
  out.rms = sqrt(ss / m);
  out.index_error = sum_fk2 > T(0) ? out.rms / sqrt(sum_fk2) : T(0);
  out.rho_e_error = m_rho > 1 ? sqrt(rho_ss / T(m_rho - 1) / T(m_rho)) : T(0);
  // mean f_k^2 over the used points times var(k), plus var(rho_e).
  out.kappa_error = sqrt(out.index_error * out.index_error * sum_fk2 / m + out.rho_e_error * out.rho_e_error);
  if (!detail::all_finite(out.rms, out.index_error, out.rho_e_error, out.kappa_error)) {
    WindowFit<T> refused{};
    refused.status = Status::kNotFinite;
    refused.evaluations = out.evaluations;
    return refused;
  }
  return out;
}

// RMS over the window's points of the difference between two curves of the family,
// kappa_a(s) = f(k_a, s) - rho_a and kappa_b(s) = f(k_b, s) - rho_b: how far apart they lie
// where the data are. The caller passes indices in [1, n] and a non-empty window.
template <typename T, int N, unsigned Terms>
T curve_gap(const Family<T, Terms>& family, const PointWindow<T, N>& w, T k_a, T rho_a, T k_b, T rho_b) noexcept {
  using std::sqrt;
  T ss = T(0);
  for (int j = 0; j < w.size(); ++j) {
    const T d = (family.kappa_prime(k_a, w[j].slip) - rho_a) - (family.kappa_prime(k_b, w[j].slip) - rho_b);
    ss += d * d;
  }
  return w.size() > 0 ? sqrt(ss / T(w.size())) : T(0);
}

}  // namespace traction::runtime
