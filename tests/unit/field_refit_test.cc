// Free-mode field fits: every reported standard error (a0..b1 and rho_e) against the
// spread of refits on fresh noise, over curves of several source models at irregular
// slips, with the squared and the Huber loss. (FieldFit.StandardErrorsMatchTheSpreadOfRefits
// holds rho_e and kappa(0.25) on one soil and the contaminated robust cases.)

#include "traction/calib/brixius.hpp"
#include "traction/fit/field_fit.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "../test_size.hpp"

namespace {

using traction::fit::FieldFitOptions;
using traction::fit::FieldFitSummary;
using traction::fit::fit_field;
using traction::fit::Loss;
namespace rt = traction::runtime;

struct Soil {
  const char* name;
  double (*kappa)(double);  // the true net traction ratio at slip s
};

double sd_of(const std::vector<double>& v) {
  double mean = 0.0, ss = 0.0;
  for (double x : v) mean += x / static_cast<double>(v.size());
  for (double x : v) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / static_cast<double>(v.size() - 1));
}

double mean_of(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m += x / static_cast<double>(v.size());
  return m;
}

double median_of(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

double mad_of(const std::vector<double>& v) {
  const double m = median_of(v);
  std::vector<double> d;
  for (double x : v) d.push_back(std::fabs(x - m));
  return median_of(d);
}

struct Spread {
  int fits = 0, with_se = 0;
  double ratio[rt::kParamCount + 1] = {};  // a0..d (d unused), rho_e last
  double trimmed[rt::kParamCount + 1] = {};  // the same over the refits within 6 robust sds of the median
  int count[rt::kParamCount + 1] = {};
  int limited = 0;
  int withheld = 0;  // refits whose a0 and c1 SEs are withheld (kUnreachedPlateau, kExtrapolationSpread)
  // a0 over the refits that withhold it: the SE the covariance would give over their sd
  double withheld_ratio = 0.0;
};

// `replicates` fits of `points` irregular slips in [0.005, 0.5] (drawn once, sorted) of
// the soil plus noise of sd `noise`; mean SE over the sd of the estimates, per parameter,
// over the refits with a standard error of it.
Spread refit_spread(const Soil& soil, Loss loss, int replicates, int points, double noise, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.005, 0.5);
  std::normal_distribution<double> e(0.0, noise);
  std::vector<double> s(static_cast<std::size_t>(points));
  for (double& x : s) x = u(rng);
  std::sort(s.begin(), s.end());
  FieldFitOptions o;
  o.loss = loss;
  o.loss_scale = 1.5 * noise;
  constexpr int kN = rt::kParamCount + 1;
  std::vector<double> est[kN], se[kN], a0_withheld, a0_would_be;
  Spread out;
  for (int rep = 0; rep < replicates; ++rep) {
    std::vector<double> y;
    for (double x : s) y.push_back(soil.kappa(x) + e(rng));
    const FieldFitSummary f = fit_field(s, y, {}, o);
    if (!f.usable()) continue;
    ++out.fits;
    if (!f.covariance_available) continue;
    ++out.with_se;
    out.limited += f.limited ? 1 : 0;
    if (!f.params_std_error[rt::kA0] && !f.a0_at_limit) {
      ++out.withheld;
      EXPECT_FALSE(f.params_std_error[rt::kC1]);
      EXPECT_TRUE(std::any_of(f.warnings.begin(), f.warnings.end(), [](const std::string& w) {
        return w.rfind("a0 and c1 have no standard error", 0) == 0;
      })) << f.full_report();
      const auto& c = f.covariance;  // over (c0, b0, c1, b1, rho_e)
      a0_withheld.push_back(f.params[rt::kA0]);
      a0_would_be.push_back(std::sqrt(std::max(0.0, c[0][0] + c[2][2] + 2.0 * c[0][2])));
    }
    for (int i = 0; i < rt::kParamCount; ++i) {
      if (!f.params_std_error[static_cast<std::size_t>(i)]) continue;
      est[i].push_back(f.params[i]);
      se[i].push_back(*f.params_std_error[static_cast<std::size_t>(i)]);
    }
    if (f.std_error.back()) {
      est[kN - 1].push_back(f.rho_e);
      se[kN - 1].push_back(*f.std_error.back());
    }
  }
  if (a0_withheld.size() >= 10) out.withheld_ratio = mean_of(a0_would_be) / sd_of(a0_withheld);
  for (int i = 0; i < kN; ++i) {
    out.count[i] = static_cast<int>(est[i].size());
    if (est[i].size() >= 10) out.ratio[i] = mean_of(se[i]) / sd_of(est[i]);
    if (est[i].size() < 10) continue;
    // A rare refit lands on another optimum (a second term standing in for the first),
    // where its SEs are local to it: the spread within 6 robust sds (1.4826 x the median
    // absolute deviation) of the median, as FieldFit.StandardErrorsMatchTheSpreadOfRefits.
    const double median = median_of(est[i]), robust_sd = 1.4826 * mad_of(est[i]);
    std::vector<double> kept, kept_se;
    for (std::size_t r = 0; r < est[i].size(); ++r)
      if (std::fabs(est[i][r] - median) <= 6.0 * robust_sd) kept.push_back(est[i][r]), kept_se.push_back(se[i][r]);
    out.trimmed[i] = mean_of(kept_se) / sd_of(kept);
  }
  return out;
}

// Each soil names the parameters whose SE is held at +-15 % (200 refits estimate an sd
// to 5 %). Where the slow term has not reached its plateau (at s = 0.5 a rate of 3 has
// reached 78 %), a0 = kappa'(s -> inf) and its amplitude c1 extrapolate past the data:
// fit_field gives them no SE (kUnreachedPlateau, kExtrapolationSpread), and the SE the
// covariance would give for a0 is checked to be off its refits' spread by more than the
// rule allows; the refits that would put a0 above kMaxTractionRatio are bounded by it,
// with no SE for a0 either (docs/accuracy.md).
TEST(FieldRefits, FreeModeStandardErrorsOfEveryParameter) {
  struct HeldSoil {
    Soil soil;
    std::vector<int> held;  // a0..b1 as runtime::kA0.., rho_e as kParamCount
    bool withholds;         // a0 and c1 without an SE on (nearly) every refit
  };
  const HeldSoil soils[] = {
      {{"two exponentials", [](double s) { return 0.6 - 0.4 * std::exp(-14.0 * s) - 0.2 * std::exp(-3.0 * s) - 0.08; }},
       {rt::kC0, rt::kB0, rt::kB1, rt::kParamCount},
       true},
      {{"Brixius Bn=30", [](double s) { return traction::calib::brixius_net_traction(30.0, s); }},
       {rt::kA0, rt::kParamCount},
       false},
  };
  const char* names[] = {"a0", "c0", "b0", "c1", "b1", "d", "rho_e"};
  const int replicates = traction::test::test_size(200, 12);
  for (const HeldSoil& h : soils) {
    for (Loss loss : {Loss::kSquared, Loss::kHuber}) {
      const Spread r = refit_spread(h.soil, loss, replicates, 300, 0.01, 20261222);
      std::printf("%-18s %-7s fits %d, with SEs %d, limited %d; mean SE / sd of refits (the same within 6 robust sds):",
                  h.soil.name, loss == Loss::kSquared ? "squared" : "huber", r.fits, r.with_se, r.limited);
      for (int i = 0; i <= rt::kParamCount; ++i)
        if (r.count[i] >= 10) std::printf(" %s %.3f (%.3f, %d)", names[i], r.ratio[i], r.trimmed[i], r.count[i]);
      std::printf("\n  a0 and c1 withheld in %d (the SE the covariance would give for a0 over their sd: %.3f)\n",
                  r.withheld, r.withheld_ratio);
      std::fflush(stdout);
      EXPECT_EQ(r.fits, replicates) << h.soil.name;
      if (traction::test::small_size()) continue;  // the spread of the refits needs the full count
      if (h.withholds) {
        EXPECT_GE(r.withheld + r.limited, 190) << h.soil.name;
        EXPECT_LT(r.count[rt::kA0], 10) << h.soil.name;
        EXPECT_LT(r.count[rt::kC1], 10) << h.soil.name;
        EXPECT_GT(std::fabs(r.withheld_ratio - 1.0), 0.15) << h.soil.name << ": the withheld SE would meet the rule";
      } else {
        EXPECT_LE(r.withheld, 10) << h.soil.name;
      }
      for (int i : h.held) {
        EXPECT_GE(r.count[i], 190) << h.soil.name << " " << names[i];
        EXPECT_NEAR(r.ratio[i], 1.0, 0.15) << h.soil.name << " " << names[i];
      }
    }
  }
}

}  // namespace
