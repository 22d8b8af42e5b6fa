// Multi-point curve identification (runtime/window_fit.hpp) against independent
// references: the curve and rho_e the points were made from, the arg-min of S(k) on a
// dense grid over k, means computed here, Monte Carlo spreads; float and double; bad
// input of every kind, and figures that would overflow.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "runtime_test_families.hpp"
#include "traction/runtime/generated_calibration.hpp"
#include "traction/runtime/window_fit.hpp"

namespace traction::runtime {
namespace {

template <typename T>
class WindowFitTest : public ::testing::Test {};
using Reals = ::testing::Types<float, double>;
TYPED_TEST_SUITE(WindowFitTest, Reals);

template <typename T>
T index_tol() {
  return sizeof(T) >= sizeof(double) ? T(1e-6) : T(2e-3);
}

// S(k) = sum (f(k, s_j) - y_j)^2 over the points marked, in double.
template <typename T, int N>
double sum_squares(const Family<double>& fam, const PointWindow<T, N>& w, const std::vector<bool>& use, double k) {
  double ss = 0.0;
  for (int j = 0; j < w.size(); ++j) {
    if (!use[j]) continue;
    const double d = fam.kappa_prime(k, static_cast<double>(w[j].slip)) - static_cast<double>(w[j].kappa_prime);
    ss += d * d;
  }
  return ss;
}

// The arg-min of S on a grid of 4000 steps over [1, n], refined by golden-section
// search in the cell around it: the reference the Newton solve is checked against.
template <typename T, int N>
double dense_argmin(const Family<double>& fam, const PointWindow<T, N>& w, const std::vector<bool>& use) {
  const int steps = 4000;
  const double n = fam.size();
  double best_k = 1.0, best = sum_squares(fam, w, use, 1.0);
  for (int i = 1; i <= steps; ++i) {
    const double k = 1.0 + (n - 1.0) * i / steps;
    const double v = sum_squares(fam, w, use, k);
    if (v < best) best = v, best_k = k;
  }
  const double h = (n - 1.0) / steps;
  double a = std::max(1.0, best_k - h), b = std::min(n, best_k + h);
  const double r = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int it = 0; it < 100; ++it) {
    const double c = b - r * (b - a), d = a + r * (b - a);
    if (sum_squares(fam, w, use, c) < sum_squares(fam, w, use, d)) {
      b = d;
    } else {
      a = c;
    }
  }
  return 0.5 * (a + b);
}

template <typename T, int N>
PointWindow<T, N> points_on(const Family<T>& fam, T k, T rho_e, const T (&slips)[N]) {
  PointWindow<T, N> w;
  for (T s : slips) w.push({s, fam.kappa_prime(k, s), rho_e});
  return w;
}

constexpr int kPoints = 16;

template <typename T>
void spread_slips(T lo, T hi, T (&s)[kPoints]) {
  for (int j = 0; j < kPoints; ++j) s[j] = lo + (hi - lo) * T(j) / T(kPoints - 1);
}

TYPED_TEST(WindowFitTest, RecoversTheCurveAndRhoOfExactPoints) {
  using T = TypeParam;
  // Exact points leave rounding only: below 1e-9 in double; in float below 1e-5, but for
  // the committed table (the linear model) whose worst is 1.26e-5.
  struct Case {
    Calibration<double> cal;
    double float_rms;
  };
  for (const Case& c : {Case{testing::two_exponential_family(), 1e-5}, Case{testing::compiled_family(), 1.5e-5},
                        Case{testing::one_exponential_family(), 1e-5}}) {
    const auto& cal = c.cal;
    const auto fam = Family<T>::make(cal.template cast<T>());
    ASSERT_TRUE(fam.ok());
    T slips[kPoints];
    spread_slips(T(0.12), T(0.3), slips);
    for (T k : {T(1.7), T(8.25), T(13), T(fam.size()) - T(0.4)}) {
      const PointWindow<T, kPoints> w = points_on(fam, k, T(0.06), slips);
      const WindowFit<T> fit = fit_window(fam, w);
      ASSERT_EQ(fit.status, Status::kOk) << status_name(fit.status) << " k " << k;
      EXPECT_NEAR(fit.index, k, index_tol<T>() * T(fam.size()));
      EXPECT_NEAR(fit.rho_e, T(0.06), T(1e-6));
      EXPECT_EQ(fit.used, kPoints);
      EXPECT_EQ(fit.rejected, 0);
      EXPECT_LT(fit.rms, sizeof(T) >= 8 ? T(1e-9) : T(c.float_rms));
      for (int i = 0; i < kParamCount; ++i) EXPECT_EQ(fit.params[i], fam.params_at(fit.index)[i]);
    }
  }
}

// Noisy points at one slip or spread out, on random families too: the index is the
// dense grid's arg-min of S, rho_e the mean of the channel (no outliers planted).
TYPED_TEST(WindowFitTest, MatchesTheDenseGridArgminOnNoisyPoints) {
  using T = TypeParam;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.004);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Calibration<double>> cals = testing::random_families(12, 5);
  cals.push_back(testing::two_exponential_family());
  cals.push_back(testing::compiled_family());
  int checked = 0;
  for (const auto& cal : cals) {
    const auto fam_d = Family<double>::make(cal);
    const auto fam = Family<T>::make(cal.template cast<T>());
    ASSERT_TRUE(fam.ok() && fam_d.ok());
    for (int trial = 0; trial < 6; ++trial) {
      const double k_true = 1.5 + (fam.size() - 2.5) * u(rng);
      const double s_lo = std::max(0.12, static_cast<double>(fam.min_slip()) + 0.02);
      const double s_at = s_lo + 0.15 * u(rng);
      PointWindow<T, kPoints> w;
      for (int j = 0; j < kPoints; ++j) {
        const double s = trial % 2 == 0 ? s_at + 0.002 * noise(rng) : s_lo + 0.2 * u(rng);
        const double rho = 0.05 + 0.3 * noise(rng);  // no point 3 sigma out: the channel's mean
        w.push({T(s), T(fam_d.kappa_prime(k_true, s) + noise(rng)), T(std::max(0.0, rho))});
      }
      const WindowFit<T> fit = fit_window(fam, w);
      if (fit.status != Status::kOk) continue;  // an outlier-free draw near the ends may leave the family
      std::vector<bool> use(kPoints, true);
      double rho_mean = 0.0;
      for (int j = 0; j < kPoints; ++j) rho_mean += static_cast<double>(w[j].rho_e) / kPoints;
      if (fit.rejected == 0) {
        EXPECT_NEAR(fit.index, dense_argmin(fam_d, w, use), sizeof(T) >= 8 ? 1e-5 : 5e-3);
        EXPECT_NEAR(fit.rho_e, rho_mean, sizeof(T) >= 8 ? 1e-12 : 1e-6);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 50);
}

// Planted gross outliers in both channels are dropped; the fit equals the dense-grid
// fit of the clean points.
TYPED_TEST(WindowFitTest, DropsPlantedOutliers) {
  using T = TypeParam;
  const auto fam_d = Family<double>::make(testing::two_exponential_family());
  const auto fam = Family<T>::make(testing::two_exponential_family().cast<T>());
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.003);
  PointWindow<T, kPoints> w;
  std::vector<bool> clean(kPoints, true);
  double rho_clean = 0.0;
  int n_rho_clean = 0;
  for (int j = 0; j < kPoints; ++j) {
    const double s = 0.15 + 0.01 * j;
    double y = fam_d.kappa_prime(14.0, s) + noise(rng);
    double rho = 0.07 + noise(rng);
    if (j == 2 || j == 9) y += 0.25, clean[j] = false;  // a glitch and a transient
    if (j == 13) y -= 0.15, clean[j] = false;
    if (j == 5) rho += 0.2; else rho_clean += rho, ++n_rho_clean;
    w.push({T(s), T(y), T(rho)});
  }
  const WindowFit<T> fit = fit_window(fam, w);
  ASSERT_EQ(fit.status, Status::kOk) << status_name(fit.status);
  EXPECT_EQ(fit.used, kPoints - 3);
  EXPECT_EQ(fit.rejected, 4);
  EXPECT_NEAR(fit.index, dense_argmin(fam_d, w, clean), sizeof(T) >= 8 ? 1e-5 : 5e-3);
  EXPECT_NEAR(fit.rho_e, rho_clean / n_rho_clean, 1e-6);
  EXPECT_NEAR(fit.index, T(14), T(0.5));
  // Without rejection (a threshold no residual exceeds) the outliers pull the fit away.
  WindowFitOptions<T> loose;
  loose.outlier_threshold = T(100);
  loose.scale_floor = T(1);
  const WindowFit<T> pulled = fit_window(fam, w, loose);
  ASSERT_EQ(pulled.status, Status::kOk);
  EXPECT_EQ(pulled.rejected, 0);
  EXPECT_GT(std::fabs(pulled.index - fit.index), T(0.5));
}

// The reported standard errors against the spread of the estimates over many noisy
// windows (Monte Carlo), and the error shrinking with more points.
TYPED_TEST(WindowFitTest, StandardErrorsMatchMonteCarlo) {
  using T = TypeParam;
  const auto fam_d = Family<double>::make(testing::two_exponential_family());
  const auto fam = Family<T>::make(testing::two_exponential_family().cast<T>());
  std::mt19937 rng(21);
  const double sigma = 0.005;
  std::normal_distribution<double> noise(0.0, sigma);
  const int runs = 400;
  double sum_k = 0, sum_k2 = 0, sum_se = 0, sum_rho = 0, sum_rho2 = 0, sum_se_rho = 0;
  int ok = 0;
  for (int r = 0; r < runs; ++r) {
    PointWindow<T, kPoints> w;
    for (int j = 0; j < kPoints; ++j) {
      const double s = 0.12 + 0.012 * j;
      w.push({T(s), T(fam_d.kappa_prime(10.0, s) + noise(rng)), T(0.06 + noise(rng))});
    }
    const WindowFit<T> fit = fit_window(fam, w);
    if (!fit.ok()) continue;
    ++ok;
    const double k = fit.index, rho = fit.rho_e;
    sum_k += k, sum_k2 += k * k, sum_se += fit.index_error;
    sum_rho += rho, sum_rho2 += rho * rho, sum_se_rho += fit.rho_e_error;
  }
  ASSERT_GT(ok, runs * 9 / 10);
  const double sd_k = std::sqrt(sum_k2 / ok - (sum_k / ok) * (sum_k / ok));
  const double sd_rho = std::sqrt(sum_rho2 / ok - (sum_rho / ok) * (sum_rho / ok));
  EXPECT_NEAR(sum_k / ok, 10.0, 3.0 * sd_k / std::sqrt(ok));  // unbiased
  EXPECT_NEAR(sum_se / ok / sd_k, 1.0, 0.2);
  EXPECT_NEAR(sum_se_rho / ok / sd_rho, 1.0, 0.2);
  EXPECT_NEAR(sd_rho, sigma / std::sqrt(kPoints), 0.2 * sigma / std::sqrt(kPoints));
}

TYPED_TEST(WindowFitTest, PointsOutsideTheFamilyAreReportedNotClamped) {
  using T = TypeParam;
  const auto fam = Family<T>::make(testing::two_exponential_family().cast<T>());
  T slips[kPoints];
  spread_slips(T(0.15), T(0.35), slips);
  PointWindow<T, kPoints> below, above;
  for (T s : slips) {
    below.push({s, fam.kappa_prime(T(1), s) - T(0.03), T(0.05)});
    above.push({s, fam.kappa_prime(T(fam.size()), s) + T(0.03), T(0.05)});
  }
  const WindowFit<T> b = fit_window(fam, below);
  const WindowFit<T> a = fit_window(fam, above);
  EXPECT_EQ(b.status, Status::kBelowFamily);
  EXPECT_EQ(a.status, Status::kAboveFamily);
  EXPECT_EQ(b.index, T(0));
  EXPECT_EQ(a.index, T(0));
  EXPECT_FALSE(a.ok());
}

TYPED_TEST(WindowFitTest, TooFewOrUninformativePoints) {
  using T = TypeParam;
  const auto fam = Family<T>::make(testing::two_exponential_family().cast<T>());
  PointWindow<T, kPoints> w;
  for (int j = 0; j < 5; ++j) w.push({T(0.2), fam.kappa_prime(T(5), T(0.2)), T(0.05)});
  EXPECT_EQ(fit_window(fam, w).status, Status::kTooFewPoints);  // 5 < min_points 8
  WindowFitOptions<T> five;
  five.min_points = 5;
  EXPECT_EQ(fit_window(fam, w, five).status, Status::kOk);
  // At a slip where all curves bunch together, no point tells them apart.
  PointWindow<T, kPoints> low;
  const T s = fam.min_slip() / T(2);
  for (int j = 0; j < kPoints; ++j) low.push({s, fam.kappa_prime(T(5), s), T(0.05)});
  EXPECT_EQ(fit_window(fam, low).status, Status::kSlipTooSmall);
  // Half the points there, half where the curves differ: the fit uses the second half.
  PointWindow<T, kPoints> mixed;
  for (int j = 0; j < kPoints; ++j) {
    const T sj = j % 2 == 0 ? s : T(0.25);
    mixed.push({sj, fam.kappa_prime(T(7), sj), T(0.05)});
  }
  const WindowFit<T> m = fit_window(fam, mixed);
  ASSERT_EQ(m.status, Status::kOk);
  EXPECT_EQ(m.used, kPoints / 2);
  EXPECT_NEAR(m.index, T(7), index_tol<T>() * T(25));
}

TYPED_TEST(WindowFitTest, RejectsBadInput) {
  using T = TypeParam;
  const T nan = std::numeric_limits<T>::quiet_NaN();
  const T inf = std::numeric_limits<T>::infinity();
  const auto fam = Family<T>::make(testing::two_exponential_family().cast<T>());
  T slips[kPoints];
  spread_slips(T(0.15), T(0.35), slips);
  const PointWindow<T, kPoints> good = points_on(fam, T(9), T(0.05), slips);
  ASSERT_TRUE(fit_window(fam, good).ok());
  EXPECT_EQ(fit_window(Family<T>{}, good).status, Status::kInvalidFamily);
  const struct {
    WindowPoint<T> p;
    Status want;
  } bad[] = {{{nan, T(0.3), T(0.05)}, Status::kNotFinite},   {{T(0.2), inf, T(0.05)}, Status::kNotFinite},
             {{T(0.2), T(0.3), -inf}, Status::kNotFinite},   {{T(-0.01), T(0.3), T(0.05)}, Status::kOutOfRange},
             {{T(0.51), T(0.3), T(0.05)}, Status::kOutOfRange}, {{T(0.2), T(2.5), T(0.05)}, Status::kOutOfRange},
             {{T(0.2), T(0.3), T(-0.01)}, Status::kOutOfRange}, {{T(0.2), T(0.3), T(1.5)}, Status::kOutOfRange}};
  for (const auto& b : bad) {
    PointWindow<T, kPoints> w = good;
    w.push(b.p);
    const WindowFit<T> fit = fit_window(fam, w);
    EXPECT_EQ(fit.status, b.want);
    EXPECT_EQ(fit.index, T(0));
    EXPECT_EQ(check_point(b.p, fam.slip_max()), b.want);
  }
  const auto with = [&](auto change) {
    WindowFitOptions<T> o;
    change(o);
    return fit_window(fam, good, o).status;
  };
  EXPECT_EQ(with([&](auto& o) { o.outlier_threshold = nan; }), Status::kNotFinite);
  EXPECT_EQ(with([&](auto& o) { o.scale_floor = inf; }), Status::kNotFinite);
  EXPECT_EQ(with([](auto& o) { o.outlier_threshold = T(0.5); }), Status::kOutOfRange);
  EXPECT_EQ(with([](auto& o) { o.scale_floor = T(0); }), Status::kOutOfRange);
  EXPECT_EQ(with([](auto& o) { o.min_points = 2; }), Status::kOutOfRange);
  EXPECT_EQ(with([](auto& o) { o.min_points = kMaxWindowPoints + 1; }), Status::kOutOfRange);
}

TEST(WindowFit, FiguresThatOverflowAreAStatusNotInfinity) {
  // A family that Family::make accepts (finite, non-negative, kappa'(s1) > 0, rising in
  // k) but whose values reach 1e285 at small slips: the residuals' squares overflow.
  // fuzz_runtime found fit_window returning kOk with rms = inf here (a0 raised to 1e278
  // so that kappa'(s1) = a0 - c0 e^(-b0 s1) is positive on every member).
  Calibration<double> cal = generated_calibration<double>();
  const double sub[kParamCount][kSubparamsPerParam] = {{1e278, -5404319552844608, 8.798873954025086e+151},
                                                       {4.6097524162811608e+285, 1.7566958106256954e-307, 0},
                                                       {10.000000000114142, 28.800006044839563, 0.0025000000000000001},
                                                       {0, 1.7292297604443629e-322, 0},
                                                       {0, 0, 0},
                                                       {0, 3.5052305278637283e-33, -1.0296821931820596e-86}};
  for (int i = 0; i < kParamCount; ++i)
    for (int j = 0; j < kSubparamsPerParam; ++j) cal.sub[i][j] = sub[i][j];
  cal.n = 234;
  cal.s1 = 0.50000000000640277;
  const auto fam = Family<double>::make(cal);
  ASSERT_TRUE(fam.ok()) << status_name(fam.status());
  PointWindow<double, 8> w;
  for (const WindowPoint<double>& p : std::vector<WindowPoint<double>>{{0.15, 0.45, 0.07},
                                                                       {0.04, 0.25, 0.001},
                                                                       {0.12, 0.3, 1e-42},
                                                                       {1.0410273767909543e-42, 1e-42, 1e-42},
                                                                       {1e-42, -1.9e-106, 1e-160},
                                                                       {3.0538029968738555e-05, 0.3, 0.07},
                                                                       {0.001, 0.12, 0.3},
                                                                       {0.000426025390625, 0.001, 2.6e-320}})
    w.push(p);
  WindowFitOptions<double> opt;
  opt.min_points = kMinWindowPoints;
  const WindowFit<double> fit = fit_window(fam, w, opt);
  EXPECT_EQ(fit.status, Status::kNotFinite);
  EXPECT_EQ(fit.index, 0.0);
  EXPECT_EQ(fit.rms, 0.0);
  EXPECT_GT(fit.evaluations, 0);
}

TEST(PointWindow, RingKeepsTheNewestPoints) {
  PointWindow<double, 4> w;
  EXPECT_EQ(w.size(), 0);
  for (int i = 0; i < 6; ++i) w.push({0.1 * i, 0.0, 0.0});
  EXPECT_TRUE(w.full());
  double sum = 0.0;
  for (int j = 0; j < w.size(); ++j) sum += w[j].slip;
  EXPECT_NEAR(sum, 0.2 + 0.3 + 0.4 + 0.5, 1e-12);
  w.clear();
  EXPECT_EQ(w.size(), 0);
}

// curve_gap: the RMS difference of two curves over the window's slips, by hand.
TEST(PointWindow, CurveGapIsTheRmsDifferenceAtThePoints) {
  const auto fam = Family<double>::make(testing::two_exponential_family());
  PointWindow<double, 3> w;
  for (double s : {0.1, 0.2, 0.3}) w.push({s, 0.0, 0.0});
  double ss = 0.0;
  for (double s : {0.1, 0.2, 0.3}) {
    const double d = (fam.kappa_prime(5.0, s) - 0.04) - (fam.kappa_prime(9.0, s) - 0.07);
    ss += d * d;
  }
  EXPECT_NEAR(curve_gap(fam, w, 5.0, 0.04, 9.0, 0.07), std::sqrt(ss / 3.0), 1e-15);
  EXPECT_EQ(curve_gap(fam, w, 5.0, 0.04, 5.0, 0.04), 0.0);
}

}  // namespace
}  // namespace traction::runtime
