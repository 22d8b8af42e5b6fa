#pragma once
// Why a runtime computation gave no number: the one status family of the runtime. Every
// entry point (look-up, set-point, supervisor, estimator, slip, tyre and load models,
// filter design) returns a Status -- or, where several reasons can hold at once (an
// estimate), a StatusSet of them -- next to its result instead of a NaN, an exception or
// an error code in a global: a controller on a microcontroller must be able to tell "no
// update" from an update and to log why, without a heap or iostreams.
//
// Values are only ever appended: logs and the firmware's traces store them as numbers.
//
// Status::kOk on a curve look-up is the paper's UPD_CON = 1; every other value is
// UPD_CON = 0 with its reason.
//
// Example:
//   traction::runtime::Status st = result.status;
//   if (st != traction::runtime::Status::kOk) log(traction::runtime::status_name(st));

#include <cmath>
#include <cstdint>

// The input checks below rely on NaN and infinity existing. -ffast-math (or
// -ffinite-math-only) lets the compiler assume they never occur and delete the checks,
// which would turn a failed sensor into a garbage set-point.
#if defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__
#error "traction runtime: do not compile with -ffast-math/-ffinite-math-only (input checks need NaN/inf)"
#endif

namespace traction::runtime {

enum class Status : std::uint8_t {
  kOk = 0,
  kNotFinite,          // an input is NaN or infinite (or a figure computed from it overflows)
  kOutOfRange,         // a finite input lies outside its documented range
  kSlipTooSmall,       // the family's curves are too close together at this slip
  kBelowFamily,        // the operating point lies below the worst curve (k = 1)
  kAboveFamily,        // the operating point lies above the best curve (k = n)
  kInvalidFamily,      // the family was rejected when it was built (see Family::make)
  kNegativeParameter,  // some q_i < 0: Theorem 1, condition 1 (or the family dips below 0)
  kFlatCurve,          // the exponential terms (nearly) vanish, c0 b0 + c1 b1 < kMinCurveSlope: Theorem 1, condition 2
  kNoTraction,         // kappa(s1) + rho_e + rho_i < kMinTraction: Theorem 1, condition 3
  kNotMonotone,        // kappa'(s; q(k)) does not rise with k where look-ups are allowed
  kNotConverged,       // a bounded iteration ran out before its tolerance was met
  kNoEstimate,         // the estimator flagged its output as not valid
  kTooFewPoints,       // a multi-point fit has fewer usable points than it needs
  kInvalidConfig,      // a configuration (estimator, tyre, filter) failed its checks when made
  kBadSignal,          // a sensor signal is NaN, infinite or beyond its SignalLimits
  kWarmingUp,          // the filters have not settled since the last (re)start
  kStandstill,         // wheel rim and vehicle both slower than the standstill speed: slip 0/0
  kOppositeDirection,  // travelling backwards, or a wheel turning against the travel
  kBadLoad,            // a wheel load at or below its minimum (lifted wheel, sensor fault)
  kNoRearLoad,         // the load balance (eq. 10) leaves no load on the rear axle
  kTyreOverload,       // the tyre's deflection reaches half its radius (beyond eq. 12)
};

// One past the largest Status value, for range checks of stored statuses.
inline constexpr int kStatusCount = static_cast<int>(Status::kTyreOverload) + 1;

// A stable snake_case identifier, for logs and JSON.
constexpr const char* status_name(Status s) noexcept {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kNotFinite: return "not_finite";
    case Status::kOutOfRange: return "out_of_range";
    case Status::kSlipTooSmall: return "slip_too_small";
    case Status::kBelowFamily: return "below_family";
    case Status::kAboveFamily: return "above_family";
    case Status::kInvalidFamily: return "invalid_family";
    case Status::kNegativeParameter: return "negative_parameter";
    case Status::kFlatCurve: return "flat_curve";
    case Status::kNoTraction: return "no_traction";
    case Status::kNotMonotone: return "not_monotone";
    case Status::kNotConverged: return "not_converged";
    case Status::kNoEstimate: return "no_estimate";
    case Status::kTooFewPoints: return "too_few_points";
    case Status::kInvalidConfig: return "invalid_config";
    case Status::kBadSignal: return "bad_signal";
    case Status::kWarmingUp: return "warming_up";
    case Status::kStandstill: return "standstill";
    case Status::kOppositeDirection: return "opposite_direction";
    case Status::kBadLoad: return "bad_load";
    case Status::kNoRearLoad: return "no_rear_load";
    case Status::kTyreOverload: return "tyre_overload";
  }
  return "unknown";
}

// One sentence for a human reading a log or the CLI's output.
constexpr const char* status_message(Status s) noexcept {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kNotFinite: return "an input is NaN or infinite";
    case Status::kOutOfRange: return "an input is outside its valid range";
    case Status::kSlipTooSmall:
      return "slip too small: the curves of the family are too close together to tell apart";
    case Status::kBelowFamily: return "the operating point lies below the worst curve of the family";
    case Status::kAboveFamily: return "the operating point lies above the best curve of the family";
    case Status::kInvalidFamily: return "the calibrated family failed its checks";
    case Status::kNegativeParameter: return "a curve parameter is negative (Theorem 1, condition 1)";
    case Status::kFlatCurve: return "the exponential terms vanish: c0 b0 + c1 b1 below kMinCurveSlope (Theorem 1, condition 2)";
    case Status::kNoTraction: return "kappa(s1) + rho_e + rho_i below kMinTraction (Theorem 1, condition 3)";
    case Status::kNotMonotone: return "the family's curves do not rise with the index";
    case Status::kNotConverged: return "the iteration limit was reached before the tolerance";
    case Status::kNoEstimate: return "the estimator reports no valid estimate";
    case Status::kTooFewPoints: return "too few usable points in the window for a curve fit";
    case Status::kInvalidConfig: return "the configuration failed its checks";
    case Status::kBadSignal: return "a sensor signal is NaN, infinite or beyond its limits";
    case Status::kWarmingUp: return "the filters have not settled yet";
    case Status::kStandstill: return "standstill: slip is not defined";
    case Status::kOppositeDirection: return "travelling backwards or a wheel turning against the travel";
    case Status::kBadLoad: return "a wheel load is at or below its minimum (lifted wheel or sensor fault)";
    case Status::kNoRearLoad: return "the load balance leaves no load on the rear axle";
    case Status::kTyreOverload: return "the tyre deflects by half its radius or more";
  }
  return "unknown status";
}

// Several reasons at once, one bit per Status (kOk is the empty set): an estimate can
// fail on one wheel for standstill and on another for its load, and a log wants both.
class StatusSet {
 public:
  constexpr StatusSet() noexcept = default;
  constexpr explicit StatusSet(Status s) noexcept : bits_(bit(s)) {}

  constexpr void add(Status s) noexcept { bits_ |= bit(s); }
  constexpr void add(StatusSet other) noexcept { bits_ |= other.bits_; }
  constexpr bool has(Status s) const noexcept { return s == Status::kOk ? bits_ == 0u : (bits_ & bit(s)) != 0u; }
  constexpr bool ok() const noexcept { return bits_ == 0u; }
  constexpr std::uint32_t bits() const noexcept { return bits_; }

  // The reason with the smallest value, kOk for the empty set.
  constexpr Status first() const noexcept {
    for (int i = 1; i < kStatusCount; ++i)
      if ((bits_ >> i) & 1u) return static_cast<Status>(i);
    return Status::kOk;
  }

  friend constexpr bool operator==(StatusSet a, StatusSet b) noexcept { return a.bits_ == b.bits_; }
  friend constexpr bool operator!=(StatusSet a, StatusSet b) noexcept { return a.bits_ != b.bits_; }

 private:
  static_assert(kStatusCount <= 32, "a StatusSet holds one bit per Status in 32 bits");
  static constexpr std::uint32_t bit(Status s) noexcept {
    return s == Status::kOk ? 0u : std::uint32_t{1} << static_cast<unsigned>(s);
  }
  std::uint32_t bits_ = 0;
};

namespace detail {
// Inputs are checked with these rather than with comparisons alone, because every
// comparison with NaN is false and would let it through a range test written the
// other way round.
template <typename T>
constexpr bool in_range(T x, T lo, T hi) noexcept {
  return x >= lo && x <= hi;  // false for NaN
}
template <typename T>
inline bool finite(T x) noexcept {
  return std::isfinite(x);
}
// Whether all are finite, in one comparison: 0 x is +-0 for a finite x and NaN for an
// infinite or NaN one, and a sum of them is 0 only if every term is (on the M4F a
// multiply-add each, where finite() costs an abs, a compare and a branch each).
template <typename T, typename... More>
inline bool all_finite(T x, More... more) noexcept {
  return ((T(0) * x) + ... + (T(0) * more)) == T(0);
}
// Whether all are 0, in one comparison: a sum of magnitudes is 0 only if every term is
// (a rounded sum of non-negative numbers is at least the largest of them).
template <typename T, typename... More>
inline bool all_zero(T x, More... more) noexcept {
  using std::fabs;
  return (fabs(x) + ... + fabs(more)) == T(0);
}
}  // namespace detail

}  // namespace traction::runtime
