// A curve's kappa_at_s1 is kappa'(s1) of its fit, for any s1: with s1 below the end of the
// data it is the curve's value there, not its value at 50 % slip (the name's origin).

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "traction/calib/brixius.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"

namespace {

using namespace traction::calib;

// Mobility numbers that data/soils.csv does not hold, in a shuffled order.
const std::vector<double> kMobility = {27, 9, 60, 13, 38, 19};

// Brixius curves at 36 irregular slips over [0, 0.5] each (not the same on every curve),
// kappa' with noise of standard deviation 0.001 and rounded to 4 decimals, as a
// spreadsheet would hold measured curves.
std::string noisy_brixius_curves(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.001);
  std::uniform_real_distribution<double> jitter(-0.4, 0.4);
  std::ostringstream t;
  t << "curve,slip,kappa_prime\n";
  for (double bn : kMobility) {
    for (int j = 0; j < 36; ++j) {
      const double s = j == 0 ? 0.0 : std::min(0.5, 0.5 * (j + jitter(rng)) / 35.0);
      const double kp = std::round(1e4 * (brixius_kappa_prime(bn, s) + (j == 0 ? 0.0 : noise(rng)))) / 1e4;
      t << "Bn=" << bn << ',' << std::round(1e5 * s) / 1e5 << ',' << kp << '\n';
    }
  }
  return t.str();
}

// The model written out (runtime/model.hpp), not through the runtime's evaluation.
double closed_form(const traction::fit::Params& q, double s) {
  return q.a0 - q.c0 * std::exp(-q.b0 * s) - q.c1 * std::exp(-q.b1 * s) - q.d * s;
}

TEST(KappaAtS1, IsEachFitsValueAtS1WhenS1EndsBeforeTheData) {
  // Measured: kappa_at_s1 equals the fit's closed form at s1 (to the last bit), and lies
  // within 0.0012 to 0.0048 of the Brixius curve there (the two exponentials' misfit of
  // its linear resistance term, plus the noise); a fitted curve's value at 50 % slip
  // differs from the one at s1 by 0.009 or more on every curve.
  constexpr double kMisfit = 0.006;
  for (std::uint64_t seed : {3u, 11u}) {
    for (double s1 : {0.3, 0.25}) {
      const CurveSet set = parse_curves_csv(noisy_brixius_curves(seed), "brixius_noisy.csv");
      CalibrationOptions o;
      o.method = Method::kPaper;
      o.s1 = s1;
      const CalibrationResult r = calibrate(set, o);
      ASSERT_EQ(r.curves.size(), kMobility.size());
      for (const CurveResult& c : r.curves) {
        const double bn = std::stod(c.label.substr(3));
        const double truth = brixius_kappa_prime(bn, s1);
        ASSERT_GT(std::fabs(closed_form(c.fit.params, 0.5) - closed_form(c.fit.params, s1)), 0.005) << c.label;
        EXPECT_NEAR(c.kappa_at_s1, closed_form(c.fit.params, s1), 1e-12) << c.label << " at s1 = " << s1;
        EXPECT_NEAR(c.kappa_at_s1, truth, kMisfit) << c.label << " at s1 = " << s1 << ", seed " << seed;
      }
    }
  }
}

}  // namespace
