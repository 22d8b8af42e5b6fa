// Optimal set-point: against a dense grid and against NLopt on random curves,
// strategies and rolling resistances; the special strategies; Theorem 1's conditions;
// bad inputs; the one-exponential search (no second exponential, no linear term) against
// the dense grid, and its check against a wrong root; steep and outsized curves, where
// the searches must still converge.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "runtime_test_families.hpp"
#include "traction/fit/maximize.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"

namespace traction::runtime {
namespace {

// J(s) written out from model.hpp, independently of setpoint.hpp's derivatives.
template <typename T>
T objective(const SetpointInput<T>& in, T s) {
  return in.sigma * net_traction_ratio(in.params, s, in.rho_e) +
         (T(1) - in.sigma) * traction_efficiency(in.params, s, in.rho_e, in.rho_i);
}

// Random problems: members of the compiled family, of the test families and of random
// families, with random sigma, rho_e, rho_i. Every fifth has sigma at 0 or 1.
std::vector<SetpointInput<double>> random_problems(int count, unsigned seed) {
  std::vector<Family<double>> fams = {Family<double>::make(testing::compiled_family()),
                                      Family<double>::make(testing::two_exponential_family()),
                                      Family<double>::make(testing::one_exponential_family()),
                                      Family<double>::make(testing::biased_family())};
  for (const auto& c : testing::random_families(30, seed)) fams.push_back(Family<double>::make(c));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<SetpointInput<double>> out;
  for (int i = 0; i < count; ++i) {
    const Family<double>& fam = fams[i % fams.size()];
    const double k = 1.0 + (fam.size() - 1) * u(rng);
    const double sigma = i % 5 == 0 ? (i % 10 == 0 ? 0.0 : 1.0) : u(rng);
    out.push_back({fam.params_at(k), 0.2 * u(rng), 0.1 * u(rng), sigma, fam.slip_max()});
  }
  return out;
}

template <typename T>
T grid_argmax(const SetpointInput<T>& in, T lo, T hi, int points) {
  T best_s = lo, best = -std::numeric_limits<T>::infinity();
  for (int i = 0; i < points; ++i) {
    const T s = lo + (hi - lo) * i / (points - 1);
    const T j = objective(in, s);
    if (j > best) {
      best = j;
      best_s = s;
    }
  }
  return best_s;
}

TEST(RuntimeSetpoint, HalleysFunctionIsJPrimeTimesDSquared) {
  // F = J' D^2, F' and F'' as setpoint.hpp writes them, against central differences of J
  // and of F, F'; kappa' alongside against model.hpp.
  for (const auto& in : random_problems(300, 20)) {
    for (double s = 0.05; s <= in.s1 - 0.01; s += 0.05) {
      const double d = kappa_prime(in.params, s) + in.rho_i;
      if (d < 0.05) continue;
      const double h = 1e-5;
      const double j_prime = (objective(in, s + h) - objective(in, s - h)) / (2 * h);
      const auto v = detail::slope(in, s);
      const auto& f = v.f;
      EXPECT_NEAR(f.g, j_prime * d * d, 1e-7 * (1 + std::fabs(f.g)));
      const auto fp = detail::slope(in, s + h).f, fm = detail::slope(in, s - h).f;
      EXPECT_NEAR(f.slope, (fp.g - fm.g) / (2 * h), 1e-5 * (1 + std::fabs(f.slope)));
      EXPECT_NEAR(f.curvature, (fp.slope - fm.slope) / (2 * h), 1e-5 * (1 + std::fabs(f.curvature)));
      EXPECT_DOUBLE_EQ(v.kappa_prime, kappa_prime(in.params, s));
      EXPECT_NEAR(detail::objective(in, s).value, objective(in, s), 1e-15);
    }
  }
}

TEST(RuntimeSetpoint, MatchesADenseGrid) {
  const int points = 100000;
  for (SearchMethod m : {SearchMethod::kHalley, SearchMethod::kGoldenSection}) {
    SetpointOptions<double> opt;
    opt.method = m;
    for (const auto& in : random_problems(1000, 21)) {
      const SetpointResult<double> r = optimal_setpoint(in, opt);
      ASSERT_EQ(r.status, Status::kOk) << status_name(r.status);
      ASSERT_GE(r.setpoint, r.s0);
      ASSERT_LE(r.setpoint, in.s1);
      const double h = (in.s1 - r.s0) / (points - 1);
      const double g = grid_argmax(in, r.s0, in.s1, points);
      ASSERT_NEAR(r.setpoint, g, opt.tolerance + h) << "sigma " << in.sigma;
      EXPECT_GE(r.objective, objective(in, g) - 1e-9);
      if (m == SearchMethod::kGoldenSection) break;  // one pass of the grid is enough for it
    }
  }
}

TEST(RuntimeSetpoint, MatchesNlopt) {
  for (const auto& in : random_problems(1000, 22)) {
    const SetpointResult<double> r = optimal_setpoint(in);
    ASSERT_EQ(r.status, Status::kOk);
    const auto ref = traction::fit::maximize_bounded([&](double s) { return objective(in, s); },
                                                     r.s0, in.s1, 1e-10);
    // NLopt's own error is ~1e-9 in s; its result may be slightly better in J only by
    // what our tolerance allows, |J''| tol^2 / 2 with |J''| < 50 here.
    ASSERT_NEAR(r.setpoint, ref.x, 1e-6 + 1e-8) << "sigma " << in.sigma << " s0 " << r.s0;
    EXPECT_GE(r.objective, ref.value - 50 * 1e-12 / 2);
  }
}

TEST(RuntimeSetpoint, GoldenSectionAgreesWithNewton) {
  SetpointOptions<double> golden;
  golden.method = SearchMethod::kGoldenSection;
  long newton_evaluations = 0, golden_evaluations = 0;
  for (const auto& in : random_problems(3000, 23)) {
    const auto a = optimal_setpoint(in);
    const auto b = optimal_setpoint(in, golden);
    ASSERT_EQ(b.status, Status::kOk);
    EXPECT_NEAR(a.setpoint, b.setpoint, 2e-6);
    EXPECT_EQ(a.s0, b.s0);
    EXPECT_LE(a.evaluations, b.evaluations);
    newton_evaluations += a.evaluations;
    golden_evaluations += b.evaluations;
  }
  // Both share s0, the end-point test and the final evaluation (4); in the interior
  // Newton needs a few evaluations where golden-section needs ~28.
  EXPECT_LT(3 * newton_evaluations, golden_evaluations);
}

TEST(RuntimeSetpoint, SigmaOneGivesS1AndSigmaZeroTheMostEfficientSlip) {
  for (auto in : random_problems(500, 24)) {
    in.sigma = 1.0;
    const auto pull = optimal_setpoint(in);
    ASSERT_EQ(pull.status, Status::kOk);
    // kappa' rises to s1 without the falling term; with it (the linear model, the
    // committed table's) kappa may peak before s1: then J = kappa's argmax.
    if (in.params.d == 0.0) EXPECT_EQ(pull.setpoint, in.s1);
    else EXPECT_NEAR(pull.setpoint, grid_argmax(in, pull.s0, in.s1, 20001), 1e-6 + (in.s1 - pull.s0) / 20000);

    in.sigma = 0.0;
    const auto eff = optimal_setpoint(in);
    ASSERT_EQ(eff.status, Status::kOk);
    const double g = grid_argmax(in, eff.s0, in.s1, 20001);
    EXPECT_NEAR(eff.setpoint, g, 1e-6 + (in.s1 - eff.s0) / 20000);
    EXPECT_NEAR(eff.objective, eff.efficiency, 1e-15);
    EXPECT_GE(eff.efficiency,
              traction_efficiency(in.params, g, in.rho_e, in.rho_i) - 1e-10);
    // The efficiency-optimal slip is below the pull-optimal one, and more pull costs
    // efficiency.
    EXPECT_LE(eff.setpoint, pull.setpoint);
    EXPECT_GE(eff.efficiency, pull.efficiency);
  }
}

TEST(RuntimeSetpoint, SetpointGrowsWithSigma) {
  for (const auto& base : random_problems(200, 25)) {
    double prev = -1.0;
    for (double sigma = 0.0; sigma <= 1.0; sigma += 0.05) {
      auto in = base;
      in.sigma = sigma;
      const auto r = optimal_setpoint(in);
      ASSERT_EQ(r.status, Status::kOk);
      EXPECT_GE(r.setpoint, prev - 2e-6);
      prev = r.setpoint;
    }
  }
}

TEST(RuntimeSetpoint, RemarkTwoLowerBound) {
  // kappa'(0) = -0.08: with rho_i = 0.04, D = kappa' + rho_i <= 0 at small slip.
  const auto fam = Family<double>::make(testing::biased_family());
  const CurveParams<double> q = fam.params_at(5.0);
  ASSERT_LT(kappa_prime(q, 0.0) + 0.04, 0.0);
  SetpointInput<double> in{q, 0.05, 0.04, 0.25, fam.slip_max()};
  const auto r = optimal_setpoint(in);
  ASSERT_EQ(r.status, Status::kOk);
  EXPECT_GT(r.s0, 0.0);
  EXPECT_NEAR(std::remainder(r.s0, 0.005), 0.0, 1e-12);  // on the 0.5 % grid
  EXPECT_GT(kappa_prime(q, r.s0) + in.rho_i, 0.0);
  EXPECT_LE(kappa_prime(q, r.s0 - 0.005) + in.rho_i, 0.0);
  // A coarser step moves s0 up to the next grid point.
  SetpointOptions<double> coarse;
  coarse.slip_step = 0.05;
  EXPECT_NEAR(optimal_setpoint(in, coarse).s0, 0.05 * std::ceil(r.s0 / 0.05 - 1e-9), 1e-12);
  // With a plain (unbiased) curve s0 = 0.
  in.params = Family<double>::make(testing::two_exponential_family()).params_at(5.0);
  EXPECT_EQ(optimal_setpoint(in).s0, 0.0);
}

TEST(RuntimeSetpoint, TheoremOneConditionsAreReported) {
  const CurveParams<double> good{0.6, 0.55, 9.0, 0.05, 0.8, 0.0};
  SetpointInput<double> in{good, 0.05, 0.04, 0.25, 0.5};
  ASSERT_EQ(optimal_setpoint(in).status, Status::kOk);
  for (int i = 0; i < kParamCount; ++i) {
    auto bad = in;
    bad.params[i] = -1e-9;
    EXPECT_EQ(optimal_setpoint(bad).status, Status::kNegativeParameter) << kParamNames[i];
  }
  auto flat = in;
  flat.params = {0.3, 0.0, 9.0, 0.2, 0.0, 0.0};  // c0 = 0 and b1 = 0: a constant
  EXPECT_EQ(optimal_setpoint(flat).status, Status::kFlatCurve);
  auto one_term = in;
  one_term.params = {0.6, 0.6, 9.0, 0.0, 0.0, 0.0};  // a single exponential is fine
  EXPECT_EQ(optimal_setpoint(one_term).status, Status::kOk);
  auto no_traction = in;
  no_traction.params = {0.1, 0.3, 1.0, 0.0, 0.0, 0.0};  // kappa'(s1) = -0.082 < -rho_i
  EXPECT_EQ(optimal_setpoint(no_traction).status, Status::kNoTraction);
}

TEST(RuntimeSetpoint, BadInputsGiveAStatusNeverANumber) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const SetpointInput<double> good{{0.6, 0.55, 9.0, 0.05, 0.8, 0.0}, 0.05, 0.04, 0.25, 0.5};
  const auto expect_no_number = [](const SetpointResult<double>& r, Status want) {
    EXPECT_EQ(r.status, want);
    EXPECT_EQ(r.setpoint, 0.0);
    EXPECT_EQ(r.s0, 0.0);
  };
  for (double bad : {nan, inf, -inf}) {
    for (int i = 0; i < kParamCount; ++i) {
      auto in = good;
      in.params[i] = bad;
      expect_no_number(optimal_setpoint(in), Status::kNotFinite);
    }
    for (double SetpointInput<double>::*field :
         {&SetpointInput<double>::rho_e, &SetpointInput<double>::rho_i,
          &SetpointInput<double>::sigma, &SetpointInput<double>::s1}) {
      auto in = good;
      in.*field = bad;
      expect_no_number(optimal_setpoint(in), Status::kNotFinite);
    }
    SetpointOptions<double> opt;
    opt.tolerance = bad;
    expect_no_number(optimal_setpoint(good, opt), Status::kNotFinite);
    opt = {};
    opt.slip_step = bad;
    expect_no_number(optimal_setpoint(good, opt), Status::kNotFinite);
  }
  const auto with = [&](auto field, double v) {
    auto in = good;
    in.*field = v;
    return optimal_setpoint(in);
  };
  expect_no_number(with(&SetpointInput<double>::sigma, -0.01), Status::kOutOfRange);
  expect_no_number(with(&SetpointInput<double>::sigma, 1.01), Status::kOutOfRange);
  expect_no_number(with(&SetpointInput<double>::rho_e, -0.01), Status::kOutOfRange);
  expect_no_number(with(&SetpointInput<double>::rho_i, 2.0), Status::kOutOfRange);
  expect_no_number(with(&SetpointInput<double>::s1, 0.0), Status::kOutOfRange);
  expect_no_number(with(&SetpointInput<double>::s1, 1.0), Status::kOutOfRange);
  SetpointOptions<double> opt;
  opt.tolerance = 1e-12;  // below what the bounded iteration guarantees
  expect_no_number(optimal_setpoint(good, opt), Status::kOutOfRange);
  opt = {};
  opt.slip_step = 1e-6;  // more than kMaxSlipSteps grid points
  expect_no_number(optimal_setpoint(good, opt), Status::kOutOfRange);
}

template <typename T, typename U>
SetpointInput<T> cast_input(const SetpointInput<U>& in) {
  SetpointInput<T> out{};
  for (int i = 0; i < kParamCount; ++i) out.params[i] = static_cast<T>(in.params[i]);
  out.rho_e = static_cast<T>(in.rho_e);
  out.rho_i = static_cast<T>(in.rho_i);
  out.sigma = static_cast<T>(in.sigma);
  out.s1 = static_cast<T>(in.s1);
  return out;
}

TEST(RuntimeSetpoint, FloatAgreesWithDouble) {
  for (SearchMethod m : {SearchMethod::kHalley, SearchMethod::kGoldenSection}) {
    SetpointOptions<float> opt;
    opt.method = m;
    for (const auto& in : random_problems(2000, 26)) {
      const auto rd = optimal_setpoint(in);
      const auto rf = optimal_setpoint(cast_input<float>(in), opt);
      ASSERT_EQ(rf.status, Status::kOk) << status_name(rf.status);
      EXPECT_NEAR(rf.setpoint, rd.setpoint, default_setpoint_tolerance<float>() + 1e-6)
          << "sigma " << in.sigma;
      EXPECT_FALSE(std::isnan(rf.setpoint));
    }
  }
}


// One-exponential problems (c1 = b1 = d = 0): members of the one-exponential test
// family and of the compiled and random families with their second exponential and
// linear term dropped; rolling resistances as random_problems' and, for every
// third, 20 times smaller (the small-rho cases where F bends most); every fourth has
// sigma in {0, 0.5} and rho_e or rho_i at 0.
std::vector<SetpointInput<double>> one_exponential_problems(int count, unsigned seed) {
  std::vector<Family<double>> fams = {Family<double>::make(testing::one_exponential_family())};
  std::vector<Calibration<double>> others = testing::random_families(30, seed);
  others.insert(others.begin(), testing::compiled_family());
  for (auto c : others) {
    for (int j = 0; j < kSubparamsPerParam; ++j) c.sub[kC1][j] = c.sub[kB1][j] = c.sub[kD][j] = 0.0;
    fams.push_back(Family<double>::make(c));
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<SetpointInput<double>> out;
  for (int i = 0; static_cast<int>(out.size()) < count; ++i) {
    const Family<double>& fam = fams[i % fams.size()];
    if (!fam.ok()) continue;
    const double k = 1.0 + (fam.size() - 1) * u(rng);
    const double scale = i % 3 == 0 ? 0.05 : 1.0;
    SetpointInput<double> in{fam.params_at(k), 0.3 * scale * u(rng), 0.1 * scale * u(rng), u(rng), fam.slip_max()};
    if (i % 4 == 0) {
      in.sigma = 0.5 * static_cast<double>(i % 8 == 0);
      (i % 16 == 0 ? in.rho_e : in.rho_i) = 0.0;
    }
    out.push_back(in);
  }
  return out;
}


TEST(RuntimeSetpoint, OneExponentialSearchMatchesADenseGridAndItsCheckHolds) {
  // The reference is the grid's argmax of J in double on the problem as the type sees
  // it; the search in T for Terms = 0 (what GeneratedFamily passes). Two or three
  // evaluations of F's sign after s1's and s0's: the root's check passed; golden
  // section, its fallback, would take about 28 more.
  const int points = 100000;
  const auto check = [&](auto zero, double tol) {
    using T = decltype(zero);
    int interior = 0;
    for (const auto& in64 : one_exponential_problems(600, 27)) {
      const SetpointInput<T> in = cast_input<T>(in64);
      const SetpointResult<T> r = optimal_setpoint<T, 0u>(in);
      ASSERT_EQ(r.status, Status::kOk) << status_name(r.status);
      const SetpointInput<double> seen = cast_input<double>(in);
      const double s0 = static_cast<double>(r.s0);
      const double h = (seen.s1 - s0) / (points - 1);
      const double g = grid_argmax(seen, s0, seen.s1, points);
      ASSERT_NEAR(static_cast<double>(r.setpoint), g, tol + h) << "sigma " << in64.sigma << " rho_e " << in64.rho_e;
      const int walk = static_cast<int>(std::lround(s0 / 0.005)) + 1;  // Remark 2's grid up to s0
      ASSERT_LE(r.evaluations, 1 + walk + 2) << "the check failed: golden section ran";
      if (g > s0 + 2 * h && g < seen.s1 - 2 * h) ++interior;
    }
    EXPECT_GT(interior, 400);
  };
  check(0.0, 1e-6);
  check(0.0f, 1e-3);
}

TEST(RuntimeSetpoint, OneExponentialCheckRefusesAWrongRoot) {
  // one_exponential_search's root starts from u(s1) = c0 exp(-b0 s1): from it the check
  // passes (two evaluations); from NaN the root fails and the check refuses it (false:
  // optimal_setpoint falls back to golden section, which still finds the optimum).
  int refused = 0;
  for (const auto& in : one_exponential_problems(300, 28)) {
    const auto good = optimal_setpoint<double, 0u>(in);
    ASSERT_EQ(good.status, Status::kOk);
    if (!(good.setpoint > good.s0 + 0.01 && good.setpoint < in.s1 - 0.01)) continue;
    const double u_s1 = in.params.c0 * std::exp(-in.params.b0 * in.s1);
    double s = 0, kp = 0;
    int evaluations = 0;
    EXPECT_TRUE(detail::one_exponential_search<0u>(in, SetpointOptions<double>{}, good.s0, in.s1, u_s1, s, kp, evaluations));
    EXPECT_NEAR(s, good.setpoint, 1e-6);
    EXPECT_LE(evaluations, 2);
    evaluations = 0;
    EXPECT_FALSE(detail::one_exponential_search<0u>(in, SetpointOptions<double>{}, good.s0, in.s1,
                                                    std::numeric_limits<double>::quiet_NaN(), s, kp, evaluations));
    double lo = good.s0, hi = in.s1;
    EXPECT_EQ(detail::golden_search<0u>(in, SetpointOptions<double>{}.tolerance, lo, hi, evaluations), Status::kOk);
    EXPECT_NEAR(lo + (hi - lo) / 2, good.setpoint, 2e-6);
    EXPECT_GT(evaluations, 20);  // golden section ran
    ++refused;
  }
  EXPECT_GT(refused, 100);
}

TEST(RuntimeSetpoint, SteepAndOutsizedCurvesConvergeInBothSearches) {
  // Curves far outside the calibrated ones (b0 up to 1e8, a0 and c0 up to 1e6): F falls
  // by hundreds of orders of magnitude within [s0, s1] and its slope underflows to 0 far
  // from the root. Halley's search must still converge (fuzz_runtime found it running
  // out of iterations half a tolerance at a time), agree with the one-exponential search
  // on the status, and in double find the optimum of a two-level dense grid of J in long
  // double (in double, J's rounding at a0 = 1e6 moves a grid's argmax past tol).
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const auto log_uniform = [&](double lo, double hi) { return lo * std::pow(hi / lo, u(rng)); };
  const int points = 4001;
  const auto check = [&](auto zero, double tol) {
    using T = decltype(zero);
    constexpr bool kAccurate = sizeof(T) >= sizeof(double);
    int ok = 0;
    for (int i = 0; i < 400; ++i) {
      const SetpointInput<double> in64{{log_uniform(1e-3, 1e6), log_uniform(1e-3, 1e6), log_uniform(10.0, 1e8), 0, 0, 0},
                                       i % 4 == 0 ? 0.0 : u(rng), i % 3 == 0 ? 0.0 : 0.5 * u(rng),
                                       i % 5 == 0 ? 0.0 : u(rng), 0.1 + 0.8 * u(rng)};
      const SetpointInput<T> in = cast_input<T>(in64);
      const SetpointInput<long double> seen = cast_input<long double>(in);
      long double fine = 0, slack = 0;  // the grid's optimum and its resolution plus tol
      for (SearchMethod method : {SearchMethod::kHalley, SearchMethod::kGoldenSection}) {
        SetpointOptions<T> opt;
        opt.method = method;
        const SetpointResult<T> generic = optimal_setpoint<T>(in, opt);
        const SetpointResult<T> one = optimal_setpoint<T, 0u>(in, opt);
        ASSERT_EQ(generic.status, one.status) << "a0 " << in64.params.a0 << " b0 " << in64.params.b0;
        if (generic.status == Status::kNoTraction) break;
        ASSERT_EQ(generic.status, Status::kOk) << status_name(generic.status) << " b0 " << in64.params.b0;
        ++ok;
        if (!kAccurate) continue;
        if (method == SearchMethod::kHalley) {  // J is unimodal: the optimum is within h of the coarse one
          const long double s0 = generic.s0, h = (seen.s1 - s0) / (points - 1);
          const long double coarse = grid_argmax(seen, s0, seen.s1, points);
          const long double lo = std::max(s0, coarse - 2 * h), hi = std::min(seen.s1, coarse + 2 * h);
          fine = grid_argmax(seen, lo, hi, points);
          slack = tol + (hi - lo) / (points - 1);
        }
        for (const SetpointResult<T>& r : {generic, one}) {
          const bool within = std::fabs(r.setpoint - fine) <= slack;
          // Golden section compares J in double: at a0 = 1e4 its rounding hides a flat
          // maximum's position, so there its resolution is a few ulps of J, not tol.
          const long double j_fine = objective(seen, fine);
          const bool as_good = method == SearchMethod::kGoldenSection &&
                               objective(seen, static_cast<long double>(r.setpoint)) >=
                                   j_fine - 8 * std::numeric_limits<double>::epsilon() * std::fabs(j_fine);
          ASSERT_TRUE(within || as_good) << "a0 " << in64.params.a0 << " b0 " << in64.params.b0 << " method "
                                         << static_cast<int>(method) << " set-point " << r.setpoint << " grid " << fine;
        }
      }
    }
    EXPECT_GT(ok, 600);
  };
  check(0.0, 1e-6);
  // Float: statuses and convergence only; at a0 = 1e6 F's terms cancel below float's
  // resolution, so its root is not the grid's.
  check(0.0f, 1e-3);
}

// Soils with no pull at any slip under the linear model (kappa' below rho_e everywhere:
// a look-up on the linear family of data/soils.csv at kappa < 0). Past kappa's peak J
// rises, falls and rises again, so the search there is the grid's: the set-point must be
// the maximiser of a dense grid of J over [s0, s1] all the same, in both searches. The
// reproduction: (0.3, -0.45, rho_e 0.9) gave 0.4331 with J = -0.4608 against
// J(0.5) = -0.4354. Measured: J within 8.3e-7 of the grid's best over 4000 soils.
TEST(RuntimeSetpoint, NoPullSoilUnderTheLinearModelKeepsTheMaximiser) {
  const auto fam = Family<double>::make(testing::linear_family());
  ASSERT_TRUE(fam.ok());
  const LookupResult<double> look = lookup_curve(fam, OperatingPoint<double>{0.3, -0.45, 0.9});
  ASSERT_TRUE(look.upd_con());
  const SetpointResult<double> repro = optimal_setpoint(SetpointInput<double>{look.params, 0.9, 0.04, 0.5, 0.5});
  ASSERT_EQ(repro.status, Status::kOk);
  EXPECT_NEAR(repro.setpoint, 0.5, 2e-6);
  EXPECT_NEAR(repro.objective, -0.4354, 5e-5);

  std::mt19937 rng(41);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int no_pull = 0, rising_again = 0;
  double worst = 0.0;
  for (int i = 0; i < 4000; ++i) {
    const CurveParams<double> q = fam.params_at(1.0 + 24.0 * u(rng));
    const SetpointInput<double> in{q, 0.2 + 0.8 * u(rng), 0.1 * u(rng), u(rng), 0.5};
    double peak = -1.0;
    for (int j = 0; j <= 1000; ++j) peak = std::max(peak, kappa_prime(q, 0.5 * j / 1000) - in.rho_e);
    if (!(peak < 0.0)) continue;
    ++no_pull;
    for (SearchMethod method : {SearchMethod::kHalley, SearchMethod::kGoldenSection}) {
      SetpointOptions<double> opt;
      opt.method = method;
      const SetpointResult<double> r = optimal_setpoint(in, opt);
      if (r.status == Status::kNoTraction) break;
      ASSERT_EQ(r.status, Status::kOk);
      const double best = grid_argmax(in, r.s0, in.s1, 20001);
      worst = std::max(worst, objective(in, best) - r.objective);
      ASSERT_LE(objective(in, best) - r.objective, 1e-6) << "set-point " << r.setpoint << ", grid " << best;
      EXPECT_NEAR(r.objective, objective(in, r.setpoint), 1e-12);
      rising_again += method == SearchMethod::kHalley && r.setpoint > 0.49;
    }
  }
  EXPECT_GT(no_pull, 1000);
  EXPECT_GT(rising_again, 100);  // the case the old bound (kappa's peak) got wrong
  EXPECT_GT(worst, 0.0);
}

// A curve of (nearly) no traction: D = kappa' + rho_i positive but denormal made
// eta_t = kappa / D overflow, and the search answered kOk with eta_t = -inf, J = -inf.
// Now such inputs give a status, and every kOk has finite figures; a curve too small to
// rise measurably (c0 b0 below kMinCurveSlope) is flat.
TEST(RuntimeSetpoint, DenormalCurvesGiveAStatusNotInfiniteFigures) {
  const double tiny = std::numeric_limits<double>::denorm_min();
  const SetpointInput<double> denormal{{9.43665e-322, 1.04248e-321, 94.2052, 0, 0, 0}, 0.145019, 1.92686e-321,
                                       0.558374, 0.5};
  EXPECT_EQ(optimal_setpoint(denormal).status, Status::kFlatCurve);
  EXPECT_EQ((optimal_setpoint<double, 0u>(denormal).status), Status::kFlatCurve);
  const SetpointInput<double> underflows{{2.5865632706146919e-231, 2.5865632706146919e-231, 0.039, 0, 0, 0},
                                         2.5e-315, 2.2e-299, 2.6e-231, 0.5};
  EXPECT_EQ(optimal_setpoint(underflows).status, Status::kFlatCurve);
  // A curve and rho_i near 1e-303: D(s1) > 0 but below kMinTraction, no traction. Past
  // "> 0" the search's steps underflowed and it answered s1 at J = 0.235 with J(0.10) =
  // 0.444 (found by fuzz_runtime).
  const SetpointInput<double> vanishing{{7.2911220195564056e-304, 10.208992004508673, 7372.8016082756658,
                                          3.1258383239770804e-308, 0, 1.6527848620991492e-304},
                                         4.1445230292290475e-316, 7.2928673118641641e-304, 4.6061740161779415e-320, 0.5};
  EXPECT_EQ(optimal_setpoint(vanishing).status, Status::kNoTraction);
  auto margin = vanishing;
  margin.params = {0.6, 0.55, 9.0, 0.0, 0.0, 0.0};  // kappa'(s1) = 0.594, rho_i denormal
  EXPECT_EQ(optimal_setpoint(margin).status, Status::kOk);
  margin.params.a0 = 0.55 * std::exp(-4.5) + 0.5 * kMinTraction;  // D(s1) half the margin
  EXPECT_EQ(optimal_setpoint(margin).status, Status::kNoTraction);
  // A real curve with denormal rolling resistances is fine.
  const SetpointInput<double> real{{0.6, 0.55, 9.0, 0.05, 0.8, 0.0}, tiny, tiny, 0.25, 0.5};
  const SetpointResult<double> r = optimal_setpoint(real);
  ASSERT_EQ(r.status, Status::kOk);
  EXPECT_TRUE(std::isfinite(r.efficiency) && std::isfinite(r.objective) && std::isfinite(r.kappa));
  // D(s1) barely positive with kappa < 0: eta_t at s1 overflows unless refused.
  const SetpointInput<double> barely{{1e-3, 1e-3, 2.0, 0, 0, 0}, 0.5, 1e-310, 0.5, 0.5};
  const SetpointResult<double> b = optimal_setpoint(barely);
  EXPECT_TRUE(b.status != Status::kOk || (std::isfinite(b.efficiency) && std::isfinite(b.objective)))
      << status_name(b.status) << " " << b.efficiency;
  // Outsized curves beyond the limits are refused, not searched with overflowing F.
  const SetpointInput<double> huge{{1e155, 1e155, 9.0, 0, 0, 0}, 0.25, 0.5, 0.5, 0.5};
  EXPECT_EQ(optimal_setpoint(huge).status, Status::kOutOfRange);
}

}  // namespace
}  // namespace traction::runtime

namespace traction::runtime {
namespace {
// The one-exponential curve with the falling linear term (the linear model's compiled-in
// family): the closed-form peak bounds the search and the cubic root takes d, in float
// and double, against a dense grid of J over [0, s1] (1e5 cells), on random curves with
// and without pull at the peak. Measured: no miss in 1000 problems per type.
template <typename T>
void expect_linear_one_exponential_matches_grid(T tolerance) {
  std::mt19937 gen(41);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int peaked = 0;
  for (int i = 0; i < 1000; ++i) {
    CurveParams<double> q{0.3 + 0.6 * u(gen), 0.0, 3.0 + 15.0 * u(gen), 0.0, 0.0, 0.4 * u(gen)};
    q.c0 = q.a0 * (0.9 + 0.2 * u(gen));
    const SetpointInput<double> in{q, (u(gen) < 0.3 ? 0.9 : 0.2) * u(gen), 0.1 * u(gen), u(gen) < 0.2 ? 0.0 : u(gen), 0.5};
    const SetpointInput<T> in_t{{T(q.a0), T(q.c0), T(q.b0), T(0), T(0), T(q.d)}, T(in.rho_e), T(in.rho_i), T(in.sigma), T(0.5)};
    const auto r = optimal_setpoint<T, kTermLinear>(in_t);
    ASSERT_EQ(r.status, Status::kOk) << i;
    double best = -1e300, best_s = 0.0;
    constexpr int kCells = 100000;
    for (int j = 0; j <= kCells; ++j) {
      const double s = 0.5 * j / kCells;
      const double kp = kappa_prime(q, s);
      if (!(kp + in.rho_i > 0.0)) continue;
      const double value = detail::objective_at(in, s, kp).value;
      if (value > best) best = value, best_s = s;
    }
    if (q.b0 * q.c0 * std::exp(-q.b0 * 0.5) < q.d) ++peaked;
    ASSERT_NEAR(double(r.setpoint), best_s, double(tolerance) + 5e-6) << i << " a0 " << q.a0 << " b0 " << q.b0 << " d " << q.d;
  }
  EXPECT_GT(peaked, 300);
}

TEST(RuntimeSetpoint, LinearOneExponentialMatchesADenseGridInFloatAndDouble) {
  expect_linear_one_exponential_matches_grid<double>(1e-6);
  expect_linear_one_exponential_matches_grid<float>(1e-3f);
}
}  // namespace
}  // namespace traction::runtime
