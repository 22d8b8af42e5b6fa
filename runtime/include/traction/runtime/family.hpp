#pragma once
// The calibrated curve family: 18 subparameters b_ij (6 rows x 3; the row of d is 0 in
// the paper's model) that give every curve parameter as a quadratic of a real curve
// index k (docs/method.md section 4, step 4, eq. 24):
//
//   q_i(k) = b_i0 + b_i1 k + b_i2 k^2,   i in {a0, c0, b0, c1, b1, d},  1 <= k <= n
//
// k = 1 is the worst soil of the reference set (lowest kappa'(50 %)) and k = n the
// best; the calibration checks that kappa'(s; q(k)) rises with k at every slip, which
// is what makes a look-up from one operating point well defined.
//
// Example (the compiled-in family, see generated_calibration.hpp):
//   constexpr auto cal = traction::runtime::generated_calibration<float>();
//   traction::runtime::CurveParams<float> q = cal.params_at(12.5f);

#include <type_traits>

#include "traction/runtime/attributes.hpp"
#include "traction/runtime/constants.hpp"
#include "traction/runtime/model.hpp"
#include "traction/runtime/status.hpp"

namespace traction::runtime {

// Number of polynomial coefficients per parameter (quadratic in k).
inline constexpr int kSubparamsPerParam = 3;

namespace detail {
// b0 + b1 k + b2 k^2 (Horner), and its derivative in k. Always inlined: at -Os gcc
// calls them, 12 calls per evaluation of f(k, s) and df/dk, which costs more
// instructions on the M4F than the arithmetic itself.
template <typename T>
TRACTION_ALWAYS_INLINE constexpr T quadratic(const T (&b)[kSubparamsPerParam], T k) noexcept {
  return b[0] + (b[1] + b[2] * k) * k;
}
template <typename T>
TRACTION_ALWAYS_INLINE constexpr T quadratic_slope(const T (&b)[kSubparamsPerParam], T k) noexcept {
  return b[1] + T(2) * b[2] * k;
}
}  // namespace detail

// Smallest value of b0 + b1 k + b2 k^2 over [lo, hi]: at an end or, when the parabola
// opens upwards, at its vertex. Exact, so condition 1 (q(k) >= 0) is checked for every
// real k, not on a grid.
template <typename T>
constexpr T quadratic_min(const T (&b)[kSubparamsPerParam], T lo, T hi) noexcept {
  const T at_lo = detail::quadratic(b, lo);
  const T at_hi = detail::quadratic(b, hi);
  T m = at_lo < at_hi ? at_lo : at_hi;
  if (b[2] > T(0)) {
    const T vertex = -b[1] / (T(2) * b[2]);
    if (vertex > lo && vertex < hi && detail::quadratic(b, vertex) < m) m = detail::quadratic(b, vertex);
  }
  return m;
}

template <typename T>
struct Calibration {
  static_assert(std::is_floating_point_v<T>,
                "a Calibration holds real subparameters: use Calibration<float> or <double>");
  T sub[kParamCount][kSubparamsPerParam];  // b_ij, row i in ParamIndex order
  int n;                                   // number of curves; k ranges over [1, n]
  T s1;                                    // upper slip bound of the family (kSlipMax)

  // q(k) by eq. (24). k is not clamped: callers pass 1 <= k <= n. Written out field
  // by field: on the Cortex-M4F at -Os a loop over q[i] costs a call of the conditional
  // chain CurveParams::operator[] per parameter, a third of a look-up's instructions.
  // The parameters of terms that Terms holds (model.hpp) are 0 without arithmetic: for
  // a family whose rows are 0 there (Family::make checks it), the same q.
  template <unsigned Terms = kAllTerms>
  constexpr CurveParams<T> params_at(T k) const noexcept {
    return rows_at<Terms>(k, [](const T(&b)[kSubparamsPerParam], T x) { return detail::quadratic(b, x); });
  }

  // dq/dk, the derivative of eq. (24), field by field for the same reason.
  template <unsigned Terms = kAllTerms>
  constexpr CurveParams<T> params_slope_at(T k) const noexcept {
    return rows_at<Terms>(k, [](const T(&b)[kSubparamsPerParam], T x) { return detail::quadratic_slope(b, x); });
  }

  // Whether the rows of the terms Terms holds are 0 (c1 and b1; d).
  template <unsigned Terms>
  bool fits_terms() const noexcept {
    const auto& b = sub;
    return ((Terms & kTermSecondExp) != 0u || detail::all_zero(b[kC1][0], b[kC1][1], b[kC1][2], b[kB1][0], b[kB1][1], b[kB1][2])) &&
           ((Terms & kTermLinear) != 0u || detail::all_zero(b[kD][0], b[kD][1], b[kD][2]));
  }

  // Each row through `row` (quadratic or its slope), the held terms' left at 0.
  template <unsigned Terms, typename Row>
  TRACTION_ALWAYS_INLINE constexpr CurveParams<T> rows_at(T k, Row row) const noexcept {
    CurveParams<T> q{row(sub[kA0], k), row(sub[kC0], k), row(sub[kB0], k), T(0), T(0), T(0)};
    if constexpr ((Terms & kTermSecondExp) != 0u) {
      q.c1 = row(sub[kC1], k);
      q.b1 = row(sub[kB1], k);
    }
    if constexpr ((Terms & kTermLinear) != 0u) q.d = row(sub[kD], k);
    return q;
  }

  template <typename U>
  constexpr Calibration<U> cast() const noexcept {
    Calibration<U> out{};
    for (int i = 0; i < kParamCount; ++i)
      for (int j = 0; j < kSubparamsPerParam; ++j) out.sub[i][j] = static_cast<U>(sub[i][j]);
    out.n = n;
    out.s1 = static_cast<U>(s1);
    return out;
  }
};

// ---------------------------------------------------------------------------------
// Family: a Calibration that has been checked once, plus the constants the look-up
// derives from it.
//
// Why a separate, validated type. The 18 numbers come from ROM, from a tool, or from a
// test; the look-up's speed and its uniqueness claim rest on properties that cannot be
// checked cheaply per call, so they are checked once, when the Family is made (at boot
// on a controller), and every look-up on a rejected family answers
// Status::kInvalidFamily instead of a number. Family::make checks:
//
//   1. every subparameter finite, 2 <= n <= kMaxCurves, 0 < s1 < 1, and the rows of
//      the terms the Family's Terms hold all 0 (kOutOfRange);
//   2. q(k) finite for all real k in [1, n] (kNotFinite);
//   3. the conditions of a valid family (visit_family_conditions, above) on the grid
//      of kMonotoneIndexSamples points per unit of k and kMonotoneSlipSamples steps of
//      slip over [0, s1]: q(k) >= 0 exactly -- Theorem 1, condition 1, for every member,
//      so that each curve is increasing and concave -- (kNegativeParameter);
//      c0 b0 + c1 b1 > 0 (kFlatCurve) and kappa'(s1) > 0 (kNoTraction), conditions 2
//      and 3; and the family ordered: f(k, s) = kappa'(s; q(k)) rises strictly with k,
//      df/dk > 0 at every grid slip where look-ups are allowed (spread >= min_spread,
//      below) (kNotMonotone). This is a check, not a proof:
//      f(k, s) = a0(k) - c0(k) e^(-b0(k) s) - c1(k) e^(-b1(k) s) with quadratic q(k)
//      is monotone in k for no structural reason -- it holds because the calibration
//      regresses q on curves that were ordered from bad to good soil -- so it has to be
//      verified for each family. A fold narrower than the grid could slip through;
//      the look-up would then still return a curve through the point (its bracket
//      always holds a root), only no longer the unique one.
//
// Slip too small to tell the curves apart. All curves start at kappa'(0) ~ 0, so near
// zero slip every operating point is "on" every curve and an estimation error of
// epsilon in kappa moves the found index by about epsilon (n - 1) / spread(s), where
//
//   spread(s) = f(n, s) - f(1, s)
//
// is the width of the family at slip s. The look-up therefore refuses points where
// spread(s) < min_spread = r * spread(s1), r = min_spread_fraction (default 0.2).
// With r = 0.2 and a typical spread(s1) ~ 0.5, an error of 0.01 in kappa costs at most
// 0.01 * 24 / 0.1 = 2.4 of 24 index steps (10 % of the family); at smaller r the
// found curve would be decided by estimator noise. The test is made on the spread at
// the given slip itself (two curve evaluations the look-up needs anyway), so it is
// exact for any family; min_slip() reports where it starts to pass
// (slip_where_spread_reaches), for documentation and tools.
//
// Example (at boot; the Family is small and can live in RAM or be made once and kept):
//   static const auto family =
//       traction::runtime::Family<float>::make(traction::runtime::generated_calibration<float>());
//   if (!family.ok()) fault(traction::runtime::status_name(family.status()));
//   float k_prime = family.kappa_prime(12.0f, 0.15f);  // curve 12 at 15 % slip
// ---------------------------------------------------------------------------------

// Bounds that keep every loop of the runtime short: the O(n) scan runs over at most
// this many curves.
inline constexpr int kMaxCurves = 256;
inline constexpr int kMonotoneSlipSamples = 64;
inline constexpr int kMonotoneIndexSamples = 4;  // per unit of k

// f(k, s) and its partial derivative in k, sharing the two exponentials.
template <typename T>
struct FamilyValue {
  T kappa_prime;  // f(k, s) = kappa'(s; q(k))
  T d_dk;         // df/dk
  T d2_dk2;       // d2f/dk2
};

// The family at one slip (Family::slice): the slip and, for a family with the linear
// term (Folded), a0's row with the linear term's folded in.
template <typename T, bool Folded>
struct FamilySlice {
  T s;
  T a0[kSubparamsPerParam];
};
template <typename T>
struct FamilySlice<T, false> {
  T s;
};

// The first slip in [0, s1] where spread(s) reaches `threshold`: the first of `samples`
// equal steps that does, refined by bisection against the step before it to adjacent
// representable slips (so exact where the spread rises through the threshold once);
// s1 when no step reaches it, 0 when s = 0 does. The look-up's min_slip(), the start of
// calib's monotonicity check and of its crossing check all come from here.
inline constexpr int kMaxSpreadSamples = 4096;
template <typename T, typename Spread>
T slip_where_spread_reaches(const Spread& spread, T s1, T threshold, int samples) noexcept {
  if (!(spread(T(0)) < threshold)) return T(0);
  const int steps = samples < 1 ? 1 : samples > kMaxSpreadSamples ? kMaxSpreadSamples : samples;
  T lo = T(0);
  T hi = s1;
  int b = 1;
  for (; b <= steps; ++b) {
    const T s = s1 * T(b) / T(steps);
    if (spread(s) >= threshold) {
      hi = s;
      break;
    }
    lo = s;
  }
  if (b > steps) return s1;
  for (int it = 0; it < 64; ++it) {
    const T mid = lo + (hi - lo) / T(2);
    if (mid <= lo || mid >= hi) break;  // no representable point left between them
    (spread(mid) >= threshold ? hi : lo) = mid;
  }
  return hi;
}

// ---------------------------------------------------------------------------------
// What a valid family is: the one definition, used by Family::make (on its grid, no
// margins), by calib's acceptance test (a finer grid, no margins) and by the constrained
// fits' feasibility test (their grid, with margins). The conditions, each required of
// value against margin:
//
//   kParam     q_i(k) >= margin_i, exactly over k in [1, n]: at k = 1, n and the
//              vertex of an upward parabola inside (Theorem 1, condition 1);
//   kSpread    spread(s1) > 0, only when the slips are gated (min_spread_fraction > 0):
//              the reference of the gate;
//   kSlopeTerm c0 b0 + c1 b1 > margin at each grid index (condition 2);
//   kKappaAtS1 kappa'(s1; q(k)) > margin at each grid index (condition 3);
//   kMonotone  df/dk > margin(s) at each grid index and grid slip (the ordering that
//              makes a look-up unique), at the slips where the family's spread reaches
//              min_spread_fraction * spread(s1) when that fraction is > 0 (where the
//              look-up answers), at every grid slip otherwise.
//
// The grid: index_per_unit (n - 1) + 1 equal steps of k over [1, n]; `slips` equal
// steps of s over [slip_from, s1] (both ends included). Why the callers' grids differ:
// the runtime checks at boot on a coarse grid (its cost on the controller); calib checks
// the finished family once, offline, on a finer one and runs the runtime's check too, in
// double and float; the constrained fits check a family that is still moving, from
// slip 0 with margins, so that it stays valid between their grid points and under
// calib's grid. Every grid size is bounded (kMaxIndexPerUnit, kMaxConditionSlips).
// ---------------------------------------------------------------------------------

enum class FamilyCondition : unsigned char { kParam, kSpread, kSlopeTerm, kKappaAtS1, kMonotone };

// One evaluated condition: where (param row, k, s; the grid indices of k and s), the
// value and the margin it must pass.
template <typename T>
struct ConditionValue {
  FamilyCondition condition;
  int param;  // kParam: the row
  int k_step;  // grid index of k (kSlopeTerm, kKappaAtS1, kMonotone)
  int s_step;  // grid index of s (kMonotone)
  T k;
  T s;
  T value;
  T margin;
  constexpr bool holds() const noexcept {
    return condition == FamilyCondition::kParam ? value >= margin : value > margin;
  }
};

template <typename T>
struct ConditionGrid {
  int index_per_unit;     // steps of k per unit of k
  int slips;              // slips over [slip_from, s1], >= 2
  T slip_from;            // in [0, s1)
  T min_spread_fraction;  // in [0, 1): > 0 gates kMonotone by the family's spread
};

inline constexpr int kMaxIndexPerUnit = 64;
inline constexpr int kMaxConditionSlips = 1024;

// The grid of Family::make: kMonotoneIndexSamples per unit of k, kMonotoneSlipSamples
// steps over [0, s1], gated at the look-up's threshold.
template <typename T>
constexpr ConditionGrid<T> runtime_condition_grid(T min_spread_fraction) noexcept {
  return {kMonotoneIndexSamples, kMonotoneSlipSamples + 1, T(0), min_spread_fraction};
}

// Margins of a strict check: every condition against 0.
template <typename T>
struct NoMargins {
  constexpr T param(int) const noexcept { return T(0); }
  constexpr T slope_term() const noexcept { return T(0); }
  constexpr T kappa_at_s1() const noexcept { return T(0); }
  constexpr T dkappa_dk(T) const noexcept { return T(0); }
};

// Evaluates every condition of `cal` on `grid` against `margins` (NoMargins' members) in
// the order above and hands each to visit(const ConditionValue<T>&), which returns false
// to stop. True when the grid is usable and every evaluated condition held; false for a
// grid or calibration out of range (n in [2, kMaxCurves], 0 < s1 < 1, grid sizes within
// their bounds) without a visit. The subparameters must be finite and q(k) finite on
// [1, n] (Family::make checks both first).
template <unsigned Terms, typename T, typename Margins, typename Visit>
bool visit_family_conditions(const Calibration<T>& cal, const ConditionGrid<T>& grid, const Margins& margins,
                             Visit&& visit) noexcept;

// Terms (model.hpp): the curve terms the family's evaluations keep. kAllTerms, the
// default, takes any calibration; a family made for fewer (the generated one, whose
// rows of held terms are 0: generated_terms()) evaluates without them, and make()
// rejects a calibration that has them (kOutOfRange).
template <typename T, unsigned Terms = kAllTerms>
class Family {
  static_assert(std::is_floating_point_v<T>, "a Family is Family<float> or Family<double>");
  static_assert((Terms & ~kAllTerms) == 0u, "Terms is a set of CurveTerm");

 public:
  // A rejected family (kInvalidFamily) until assigned from make(). It is constant-
  // initialised, so a firmware can keep its Family in a global without a static
  // constructor and fill it in at boot.
  constexpr Family() noexcept = default;

  static Family make(const Calibration<T>& cal,
                     T min_spread_fraction = T(kDefaultMinSpreadFraction)) noexcept {
    Family f;
    f.cal_ = cal;
    f.status_ = f.check(min_spread_fraction);
    if (f.status_ != Status::kOk) {
      f.min_spread_ = T(0);
      f.min_slip_ = T(0);
    }
    return f;
  }

  constexpr Status status() const noexcept { return status_; }
  constexpr bool ok() const noexcept { return status_ == Status::kOk; }
  constexpr const Calibration<T>& calibration() const noexcept { return cal_; }
  constexpr int size() const noexcept { return cal_.n; }
  constexpr T slip_max() const noexcept { return cal_.s1; }
  constexpr T min_spread() const noexcept { return min_spread_; }
  constexpr T min_slip() const noexcept { return min_slip_; }

  static constexpr unsigned terms() noexcept { return Terms; }

  constexpr CurveParams<T> params_at(T k) const noexcept { return cal_.template params_at<Terms>(k); }
  T spread(T s) const noexcept { return kappa_prime(T(cal_.n), s) - kappa_prime(T(1), s); }

  // The family at one slip s: a0's row with the linear term's folded in. At a fixed slip
  // a0(k) - d(k) s is one quadratic in k, rows b_a0 - s b_d, so f(k, s) is the curve
  // without its linear term on that row; a look-up evaluates at one slip several times
  // and folds once. Without the linear term, the slip alone.
  using Slice = FamilySlice<T, (Terms & kTermLinear) != 0u>;
  TRACTION_ALWAYS_INLINE Slice slice(T s) const noexcept {
    const auto& b = cal_.sub;
    if constexpr ((Terms & kTermLinear) != 0u)
      return Slice{s, {b[kA0][0] - s * b[kD][0], b[kA0][1] - s * b[kD][1], b[kA0][2] - s * b[kD][2]}};
    else
      return Slice{s};
  }

  // df/dk = sum_i (d kappa'/d q_i) (d q_i/d k) with d q_i/d k = b_i1 + 2 b_i2 k, and
  // d2f/dk2 with d2 q_i/dk2 = 2 b_i2 (curve_jet's parts in k, model.hpp), at the slice's s.
  FamilyValue<T> value(const Slice& at, T k) const noexcept {
    constexpr bool linear = (Terms & kTermLinear) != 0u;
    constexpr unsigned kept = Terms & ~unsigned{kTermLinear};  // folded into a0's row
    const auto& b = cal_.sub;
    const T(&a0)[kSubparamsPerParam] = row_a0(at);
    const CurveParams<T> half_curvature{a0[2], b[kC0][2], b[kB0][2], b[kC1][2], b[kB1][2], T(0)};
    // q(k) through rows_at, which is inlined, not params_at: the look-up's hot loop saves
    // a call per evaluation.
    const auto quadratic = [](const T(&row)[kSubparamsPerParam], T x) { return detail::quadratic(row, x); };
    CurveParams<T> q = cal_.template rows_at<kept>(k, quadratic);
    CurveParams<T> v = cal_.template params_slope_at<kept>(k);
    if constexpr (linear) {
      q.a0 = quadratic(a0, k);
      v.a0 = detail::quadratic_slope(a0, k);
    }
    const CurveJet<T> j = curve_jet<kJetIndex | kJetIndex2, kept>(q, at.s, v, half_curvature);
    return FamilyValue<T>{j.value, j.dk, j.dkk};
  }
  FamilyValue<T> value(T k, T s) const noexcept { return value(slice(s), k); }

  // f(k, s) alone, as value() computes it (on the slice, so the two agree exactly).
  T kappa_prime(T k, T s) const noexcept {
    constexpr unsigned kept = Terms & ~unsigned{kTermLinear};
    CurveParams<T> q = params_at(k);
    if constexpr ((Terms & kTermLinear) != 0u) q.a0 = detail::quadratic(row_a0(slice(s)), k);
    return runtime::kappa_prime<kept>(q, s);
  }

 private:
  TRACTION_ALWAYS_INLINE const T (&row_a0(const Slice& at) const noexcept)[kSubparamsPerParam] {
    if constexpr ((Terms & kTermLinear) != 0u)
      return at.a0;
    else
      return cal_.sub[kA0];
  }

  template <unsigned Tm, typename U, typename M, typename V>
  friend bool visit_family_conditions(const Calibration<U>&, const ConditionGrid<U>&, const M&, V&&) noexcept;

  // The embedded twin of visit_family_conditions on runtime_condition_grid(): the same
  // conditions in the same order, written out without the visitor for the firmware's
  // code size; tests hold the two equal on a corpus of families (runtime_family_test.cc).
  Status check(T min_spread_fraction) noexcept {
    for (int i = 0; i < kParamCount; ++i)
      for (int j = 0; j < kSubparamsPerParam; ++j)
        if (!detail::finite(cal_.sub[i][j])) return Status::kNotFinite;
    if (!detail::finite(cal_.s1) || !detail::finite(min_spread_fraction)) return Status::kNotFinite;
    if (cal_.n < 2 || cal_.n > kMaxCurves || !(cal_.s1 > T(0) && cal_.s1 < T(1)) ||
        !(min_spread_fraction > T(0) && min_spread_fraction < T(1)) || !cal_.template fits_terms<Terms>())
      return Status::kOutOfRange;
    const T n = T(cal_.n);
    for (int i = 0; i < kParamCount; ++i) {
      // Finite subparameters can still give an infinite q(k) (1e308 k^2): its largest
      // value over [1, n], the smallest of the negated quadratic's, must be finite.
      const T negated[kSubparamsPerParam] = {-cal_.sub[i][0], -cal_.sub[i][1], -cal_.sub[i][2]};
      if (!detail::finite(quadratic_min(negated, T(1), n))) return Status::kNotFinite;
    }
    for (int i = 0; i < kParamCount; ++i)
      if (quadratic_min(cal_.sub[i], T(1), n) < T(0)) return Status::kNegativeParameter;
    const T full = spread(cal_.s1);
    if (!(full > T(0))) return Status::kNotMonotone;
    min_spread_ = min_spread_fraction * full;

    const int index_samples = (cal_.n - 1) * kMonotoneIndexSamples;
    for (int j = 0; j <= index_samples; ++j) {
      const CurveParams<T> q = params_at(T(1) + (n - T(1)) * T(j) / T(index_samples));
      if (!(slope_term(q) > T(0))) return Status::kFlatCurve;
      if (!(runtime::kappa_prime<Terms>(q, cal_.s1) > T(0))) return Status::kNoTraction;
    }
    for (int i = 0; i <= kMonotoneSlipSamples; ++i) {
      const T s = cal_.s1 * T(i) / T(kMonotoneSlipSamples);
      if (spread(s) < min_spread_) continue;
      const Slice at = slice(s);
      for (int j = 0; j <= index_samples; ++j) {
        const T k = T(1) + (n - T(1)) * T(j) / T(index_samples);
        if (!(value(at, k).d_dk > T(0))) return Status::kNotMonotone;
      }
    }
    // One step: spread(s1) = full > min_spread, so the bisection runs over [0, s1].
    min_slip_ = slip_where_spread_reaches([this](T s) { return spread(s); }, cal_.s1, min_spread_, 1);
    return Status::kOk;
  }

  Calibration<T> cal_{};
  T min_spread_ = T(0);
  T min_slip_ = T(0);
  Status status_ = Status::kInvalidFamily;
};

template <unsigned Terms, typename T, typename Margins, typename Visit>
bool visit_family_conditions(const Calibration<T>& cal, const ConditionGrid<T>& grid, const Margins& margins,
                             Visit&& visit) noexcept {
  if (cal.n < 2 || cal.n > kMaxCurves || !(cal.s1 > T(0) && cal.s1 < T(1)) || grid.index_per_unit < 1 ||
      grid.index_per_unit > kMaxIndexPerUnit || grid.slips < 2 || grid.slips > kMaxConditionSlips ||
      !(grid.slip_from >= T(0) && grid.slip_from < cal.s1) ||
      !(grid.min_spread_fraction >= T(0) && grid.min_spread_fraction < T(1)))
    return false;
  // The family's own f, df/dk and spread, on a Family that is not checked (the check is
  // what this is).
  Family<T, Terms> f;
  f.cal_ = cal;
  bool all = true;
  const auto see = [&](const ConditionValue<T>& c) {
    all = all && c.holds();
    return visit(c);
  };
  const T n = T(cal.n);
  for (int i = 0; i < kParamCount; ++i) {
    const T(&b)[kSubparamsPerParam] = cal.sub[i];
    const T vertex = b[2] > T(0) ? -b[1] / (T(2) * b[2]) : T(0);
    const T at[3] = {T(1), n, vertex};
    const int points = b[2] > T(0) && vertex > T(1) && vertex < n ? 3 : 2;
    for (int p = 0; p < points; ++p)
      if (!see({FamilyCondition::kParam, i, 0, 0, at[p], T(0), detail::quadratic(b, at[p]), margins.param(i)}))
        return false;
  }
  const bool gated = grid.min_spread_fraction > T(0);
  const T full = f.spread(cal.s1);
  if (gated && !see({FamilyCondition::kSpread, 0, 0, 0, n, cal.s1, full, T(0)})) return false;
  const T min_spread = grid.min_spread_fraction * full;
  const int k_steps = grid.index_per_unit * (cal.n - 1);
  const auto k_at = [&](int a) { return T(1) + (n - T(1)) * T(a) / T(k_steps); };
  for (int a = 0; a <= k_steps; ++a) {
    const T k = k_at(a);
    const CurveParams<T> q = cal.template params_at<Terms>(k);
    if (!see({FamilyCondition::kSlopeTerm, 0, a, 0, k, T(0), slope_term(q), margins.slope_term()})) return false;
    if (!see({FamilyCondition::kKappaAtS1, 0, a, 0, k, cal.s1, kappa_prime<Terms>(q, cal.s1), margins.kappa_at_s1()}))
      return false;
  }
  for (int b = 0; b < grid.slips; ++b) {
    const T s = grid.slip_from + (cal.s1 - grid.slip_from) * T(b) / T(grid.slips - 1);
    if (gated && f.spread(s) < min_spread) continue;
    const T margin = margins.dkappa_dk(s);
    for (int a = 0; a <= k_steps; ++a) {
      const T k = k_at(a);
      if (!see({FamilyCondition::kMonotone, 0, a, b, k, s, f.value(k, s).d_dk, margin})) return false;
    }
  }
  return all;
}

}  // namespace traction::runtime
