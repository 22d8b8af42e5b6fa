#pragma once
// Curve families for the runtime tests. The tests must hold for whatever family the
// calibration writes into generated/traction_params.hpp, so they run on that one and
// on families built here from known subparameters, including random ones.

#include <random>
#include <vector>

#include "traction/runtime/family.hpp"
#include "traction/runtime/generated_calibration.hpp"

namespace traction::runtime::testing {

// The quadratic in k through three values at k = 1, (1 + n) / 2, n.
inline void quadratic_through(double first, double mid, double last, int n, double (&b)[3]) {
  const double k1 = 1.0, k2 = 0.5 * (1.0 + n), k3 = n;
  // Newton divided differences, expanded to b0 + b1 k + b2 k^2.
  const double d12 = (mid - first) / (k2 - k1);
  const double d23 = (last - mid) / (k3 - k2);
  const double c2 = (d23 - d12) / (k3 - k1);
  const double c1 = d12 - c2 * (k1 + k2);
  b[2] = c2;
  b[1] = c1;
  b[0] = first - c1 * k1 - c2 * k1 * k1;
}

// A family through three curves (worst, middle, best soil) given as q.
inline Calibration<double> family_through(const CurveParams<double>& worst,
                                          const CurveParams<double>& mid,
                                          const CurveParams<double>& best, int n = 25,
                                          double s1 = kSlipMax) {
  Calibration<double> cal{};
  for (int i = 0; i < kParamCount; ++i) quadratic_through(worst[i], mid[i], best[i], n, cal.sub[i]);
  cal.n = n;
  cal.s1 = s1;
  return cal;
}

// Two exponentials, bias-free (kappa'(0) = 0), kappa'(50 %) from about 0.33 to 0.83:
// the shape of a calibrated family of Brixius-like soils.
inline Calibration<double> two_exponential_family() {
  return family_through({0.36, 0.30, 6.0, 0.06, 0.8, 0.0}, {0.62, 0.54, 8.0, 0.08, 0.6, 0.0},
                        {0.86, 0.76, 11.0, 0.10, 0.5, 0.0});
}

// One exponential only (c1 = b1 = 0 throughout), like the placeholder header.
inline Calibration<double> one_exponential_family() {
  return family_through({0.40, 0.40, 7.0, 0.0, 0.0, 0.0}, {0.60, 0.60, 7.6, 0.0, 0.0, 0.0},
                        {0.88, 0.88, 8.2, 0.0, 0.0, 0.0}, 25);
}

// kappa'(0) = -0.08 below -rho_i for small rho_i: Remark 2's lower bound s0 > 0.
inline Calibration<double> biased_family() {
  return family_through({0.30, 0.38, 5.0, 0.0, 0.0, 0.0}, {0.55, 0.63, 6.0, 0.0, 0.0, 0.0},
                        {0.80, 0.88, 7.0, 0.0, 0.0, 0.0}, 11);
}

inline Calibration<double> compiled_family() { return generated_calibration<double>(); }

// The family `calibrate --curves data/soils.csv --model two_exponential_linear` writes:
// one exponential and the falling linear term d s (rows a0, c0, b0, c1, b1, d).
inline Calibration<double> linear_family() {
  Calibration<double> cal{{{0.40912890318493733, 0.037121084326592446, -0.0007277386549282335},
                           {0.4090958498625493, 0.037120959444108696, -0.0007277789157556142},
                           {7.423920399841257, 0.012389650426812858, -0.00040224842865312755},
                           {0.0, 0.0, 0.0},
                           {0.0, 0.0, 0.0},
                           {0.2022153476662319, -0.009281701008401444, 0.00014624894690203267}},
                          25,
                          0.5};
  return cal;
}

// Random families through three random, ordered curves; only those Family::make
// accepts (most do) are returned.
inline std::vector<Calibration<double>> random_families(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Calibration<double>> out;
  for (int attempt = 0; static_cast<int>(out.size()) < count && attempt < 50 * count; ++attempt) {
    const double a_worst = 0.25 + 0.2 * u(rng);
    const double a_best = a_worst + 0.2 + 0.4 * u(rng);
    const double c1 = 0.1 * u(rng);
    const double bias = 0.03 * (u(rng) - 0.5);
    const double b0 = 3.0 + 12.0 * u(rng), b0_gain = 1.0 + 0.8 * u(rng);
    const double b1 = 2.0 * u(rng);
    const auto curve = [&](double t) {
      const double a0 = a_worst + t * (a_best - a_worst);
      return CurveParams<double>{a0, a0 - c1 + bias, b0 * (1.0 + (b0_gain - 1.0) * t), c1, b1, 0.0};
    };
    const int n = 5 + static_cast<int>(40 * u(rng));
    const Calibration<double> cal = family_through(curve(0.0), curve(0.5 + 0.1 * (u(rng) - 0.5)),
                                                   curve(1.0), n, 0.4 + 0.2 * u(rng));
    if (Family<double>::make(cal).ok()) out.push_back(cal);
  }
  return out;
}

}  // namespace traction::runtime::testing
