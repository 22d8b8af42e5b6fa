// The Kalman filter (runtime/kalman.hpp) against independent references: the
// closed-form steady state of a scalar random walk, the empirical error of a simulated
// linear system for which the filter is optimal, and the tractor simulated forwards
// from the dynamics (vehicle_sim.hpp), noiseless and with white sensor noise.

#include "traction/runtime/kalman.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "vehicle_sim.hpp"

namespace {

using namespace traction::runtime;
using traction::test::SimVehicle;

constexpr double kTs = 0.001;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// x[n+1] = x[n] + w, z = x + e: the prior variance P- solves P = P - P^2 / (P + r) + q,
// i.e. P- = (q + sqrt(q^2 + 4 q r)) / 2, and the posterior is P- r / (P- + r).
template <typename T>
void scalar_random_walk(double tol) {
  const T q = T(0.01), r = T(0.25);
  KalmanFilter<T, 1> kf;
  const T x0[1] = {T(0)}, p0[1] = {T(10)}, f[1][1] = {{T(1)}}, u[1] = {T(0)}, qd[1] = {q}, h[1] = {T(1)};
  ASSERT_EQ(kf.reset(x0, p0), Status::kOk);
  for (int i = 0; i < 300; ++i) {
    ASSERT_EQ(kf.predict(f, u, qd), Status::kOk);
    ASSERT_EQ(kf.update(h, T(0.3), r), Status::kOk);
  }
  const double prior = (double(q) + std::sqrt(double(q) * double(q) + 4.0 * double(q) * double(r))) / 2.0;
  const double posterior = prior * double(r) / (prior + double(r));
  EXPECT_NEAR(kf.covariance(0, 0), posterior, tol * posterior);
  EXPECT_NEAR(kf.last_innovation_variance(), prior + double(r), tol * (prior + double(r)));
  EXPECT_NEAR(kf.state(0), 0.3, tol);  // a constant measurement is followed exactly
}

TEST(KalmanFilter, ScalarRandomWalkReachesTheClosedFormSteadyState) {
  scalar_random_walk<double>(1e-12);
  scalar_random_walk<float>(1e-5);
}

// Position and velocity with white acceleration and position noise, measured in
// position: the filter is the optimal estimator, so over many independent runs the mean
// squared error of each state must equal the filter's variance, and the normalised
// innovations must have unit variance.
TEST(KalmanFilter, CovarianceMatchesTheEmpiricalErrorOfALinearSystem) {
  const double dt = 0.1, qa = 0.5, qp = 0.01, r = 0.2;
  const double f[2][2] = {{1.0, dt}, {0.0, 1.0}}, u[2] = {0.0, 0.0}, q[2] = {qp, qa * dt}, h[2] = {1.0, 0.0};
  const double x0[2] = {0.0, 0.0}, p0[2] = {1.0, 1.0};
  std::mt19937_64 rng(42);
  std::normal_distribution<double> normal;
  constexpr int kRuns = 2000, kSteps = 60;
  double se[2] = {0.0, 0.0}, var[2] = {0.0, 0.0}, nis = 0.0;
  for (int run = 0; run < kRuns; ++run) {
    double x[2] = {normal(rng), normal(rng)};  // drawn from the prior N(x0, p0)
    KalmanFilter<double, 2> kf;
    ASSERT_EQ(kf.reset(x0, p0), Status::kOk);
    for (int n = 0; n < kSteps; ++n) {
      x[0] = x[0] + dt * x[1] + std::sqrt(qp) * normal(rng);
      x[1] = x[1] + std::sqrt(qa * dt) * normal(rng);
      ASSERT_EQ(kf.predict(f, u, q), Status::kOk);
      ASSERT_EQ(kf.update(h, x[0] + std::sqrt(r) * normal(rng), r), Status::kOk);
      if (n == kSteps - 1) nis += kf.last_innovation() * kf.last_innovation() / kf.last_innovation_variance();
    }
    for (int i = 0; i < 2; ++i) {
      se[i] += (kf.state(i) - x[i]) * (kf.state(i) - x[i]);
      var[i] += kf.covariance(i, i);
    }
  }
  // Means of 2000 chi-square(1) variables: relative sd sqrt(2 / 2000) = 3.2 %.
  for (int i = 0; i < 2; ++i) EXPECT_NEAR(se[i] / var[i], 1.0, 0.12) << i;
  EXPECT_NEAR(nis / kRuns, 1.0, 0.12);
}

TEST(KalmanFilter, BadInputsLeaveTheStateAlone) {
  KalmanFilter<double, 2> kf;
  const double x0[2] = {1.0, 2.0}, p0[2] = {1.0, 1.0}, bad_p0[2] = {1.0, -1.0}, nan_x0[2] = {kNaN, 0.0};
  EXPECT_EQ(kf.reset(nan_x0, p0), Status::kNotFinite);
  EXPECT_EQ(kf.reset(x0, bad_p0), Status::kOutOfRange);
  ASSERT_EQ(kf.reset(x0, p0), Status::kOk);
  const double f[2][2] = {{1.0, 0.0}, {0.0, 1.0}}, nan_f[2][2] = {{1.0, kNaN}, {0.0, 1.0}};
  const double u[2] = {0.0, 0.0}, q[2] = {0.1, 0.1}, neg_q[2] = {0.1, -0.1}, h[2] = {1.0, 0.0};
  const double huge_f[2][2] = {{1e300, 0.0}, {0.0, 1.0}};
  EXPECT_EQ(kf.predict(nan_f, u, q), Status::kNotFinite);
  EXPECT_EQ(kf.predict(f, u, neg_q), Status::kOutOfRange);
  EXPECT_EQ(kf.predict(huge_f, u, q), Status::kNotFinite);  // P overflows
  EXPECT_EQ(kf.update(h, kNaN, 1.0), Status::kNotFinite);
  EXPECT_EQ(kf.update(h, 1.0, 0.0), Status::kOutOfRange);
  EXPECT_EQ(kf.update(h, 1.0, kNaN), Status::kNotFinite);
  EXPECT_EQ(kf.add_variance(2, 1.0), Status::kOutOfRange);
  EXPECT_EQ(kf.add_variance(0, -1.0), Status::kOutOfRange);
  EXPECT_EQ(kf.state(0), 1.0);
  EXPECT_EQ(kf.state(1), 2.0);
  EXPECT_EQ(kf.covariance(0, 0), 1.0);
  EXPECT_EQ(kf.covariance(0, 1), 0.0);
}

Estimate<double> run_kalman(KalmanTractionEstimator<double>& est, const SimVehicle& sim, double from, double to) {
  Estimate<double> e{};
  for (long i = std::lround(from / kTs); i <= std::lround(to / kTs); ++i)
    e = est.update(sim.input(static_cast<double>(i) * kTs));
  return e;
}

// dv/dt comes from the model with the state's mu and rho_e: their errors times F_z / m
// and g, about ten times theirs.
void expect_truth(const SimVehicle& sim, const Estimate<double>& e, double tol) {
  traction::test::expect_truth(sim, e, tol, 10.0 * tol);
}

TEST(KalmanEstimator, NoiselessSignalsConvergeToTheTruth) {
  // The model is exact for constant parameters and accelerations (A^2 = 0), so the
  // truth is a fixed point and the error decays with the slowest filter mode.
  for (const double accel : {0.0, 0.6}) {
    SimVehicle sim;
    sim.accel = accel;
    KalmanTractionEstimator<double> est(sim.config(kTs), KalmanTuning<double>{});
    ASSERT_TRUE(est.configured());
    expect_truth(sim, run_kalman(est, sim, 0.0, 4.0), 1e-6);
    EXPECT_EQ(est.changes(), 0);
  }
  SimVehicle slope;
  slope.pitch = 0.08;
  slope.accel_z = 0.3;
  slope.draft_vertical = 6000.0;
  KalmanTractionEstimator<double> est(slope.config(kTs), KalmanTuning<double>{});
  expect_truth(slope, run_kalman(est, slope, 0.0, 4.0), 1e-6);
}

TEST(KalmanEstimator, FloatConvergesToSinglePrecision) {
  SimVehicle sim;
  sim.accel = 0.5;
  KalmanTractionEstimator<float> est(sim.float_config(0.001f), KalmanTuning<float>{});
  ASSERT_TRUE(est.configured());
  Estimate<float> e{};
  for (int i = 0; i <= 4000; ++i) e = est.update(sim.float_input(i * kTs));
  ASSERT_TRUE(e.ok()) << e.status.bits();
  // The float model rounds v and w_j at 6e-8 relative every step; rho_e sees that
  // through the speed's small gain g. Measured: mu 2.6e-7, rho_e and kappa 5.5e-6.
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(e.mu[j], sim.mu[j], 3e-6) << j;
  EXPECT_NEAR(e.rho_e, sim.rho_e, 5e-5);
  EXPECT_NEAR(e.kappa, sim.kappa(), 5e-5);
  EXPECT_NEAR(e.slip, sim.vehicle_slip(), 1e-4);
  EXPECT_EQ(est.changes(), 0);
}

// A new soil: rho_e jumps by 0.05 while mu, slips and speeds stay (the draft takes the
// difference). The detector sees the run of speed innovations, re-opens rho_e and
// withholds estimates for settle_time; without it the slow random walk takes seconds.
TEST(KalmanEstimator, DetectsARhoEJumpAndSettlesOnTheNewValue) {
  SimVehicle before, after;
  after.rho_e = before.rho_e + 0.05;
  KalmanTuning<double> tuning;
  KalmanTractionEstimator<double> est(before.config(kTs), tuning);
  expect_truth(before, run_kalman(est, before, 0.0, 2.0), 1e-6);
  long withheld = 0;
  Estimate<double> e{};
  for (long i = 2001; i <= 2600; ++i) {
    e = est.update(after.input(static_cast<double>(i) * kTs));
    withheld += e.status == StatusSet(Status::kWarmingUp);
  }
  EXPECT_EQ(est.changes(), 1);
  EXPECT_EQ(withheld, est.settle_samples());
  EXPECT_NEAR(e.rho_e, after.rho_e, 2e-3);
  expect_truth(after, run_kalman(est, after, 2.601, 5.0), 1e-5);

  tuning.change_threshold = 0.0;  // no detection: the random walk alone
  KalmanTractionEstimator<double> plain(before.config(kTs), tuning);
  run_kalman(plain, before, 0.0, 2.0);
  e = run_kalman(plain, after, 2.001, 2.05);
  EXPECT_EQ(plain.changes(), 0);
  EXPECT_GT(std::fabs(e.rho_e - after.rho_e), 1e-2);  // still on its way 50 ms later
}

// The sample with white noise of the tuning's levels on every channel the filter
// expects it on.
template <typename T>
EstimatorInput<T> with_noise(EstimatorInput<T> in, const KalmanTuning<T>& t, std::mt19937_64& rng) {
  std::normal_distribution<T> normal;
  for (int j = 0; j < 4; ++j) {
    in.omega[j] += t.wheel_speed_noise * normal(rng);
    in.torque[j] += t.torque_noise * normal(rng);
  }
  in.speed += t.speed_noise * normal(rng);
  in.draft += t.draft_noise * normal(rng);
  in.front_load[0] += t.load_noise * normal(rng);
  in.front_load[1] += t.load_noise * normal(rng);
  return in;
}

// White noise on exactly the channels the model takes it on (wheel speeds, speed:
// measurement; torques, draft: inputs). The truth has constant mu_j and rho_e, a
// random walk with zero increments, so the filter's variance (which allows for the
// tuned increments) must bound the empirical error, and the bound must be tight to a
// small factor (measured: 0.22 for rho_e and kappa). Time average over 30 s after the
// start-up (correlation time about 0.1 s: some 300 independent samples).
TEST(KalmanEstimator, RhoEVarianceMatchesTheEmpiricalErrorUnderWhiteNoise) {
  SimVehicle sim;
  KalmanTuning<double> tuning;
  tuning.load_noise = 0.0;
  tuning.change_threshold = 0.0;
  KalmanTractionEstimator<double> est(sim.config(kTs), tuning);
  std::mt19937_64 rng(7);
  double se = 0.0, var = 0.0, kappa_se = 0.0, kappa_var = 0.0;
  long n = 0;
  for (long i = 0; i <= 32000; ++i) {
    const Estimate<double> e = est.update(with_noise(sim.input(static_cast<double>(i) * kTs), tuning, rng));
    if (i < 2000) continue;
    ASSERT_TRUE(e.ok()) << i;
    se += (e.rho_e - sim.rho_e) * (e.rho_e - sim.rho_e);
    var += est.rho_e_variance();
    kappa_se += (e.kappa - sim.kappa()) * (e.kappa - sim.kappa());
    kappa_var += est.kappa_variance();
    ++n;
  }
  EXPECT_GT(se / var, 0.1);
  EXPECT_LT(se / var, 1.0);
  EXPECT_GT(kappa_se / kappa_var, 0.1);
  EXPECT_LT(kappa_se / kappa_var, 1.0);
  EXPECT_LT(std::sqrt(var / static_cast<double>(n)), 2e-3);  // and the tuning's rho_e is that precise
}

// Float over two minutes of noisy samples (120 000 Joseph-form updates of each kind):
// the covariance stays finite and positive, no estimate is lost after the start, and
// the error stays at the noise's level (measured: max |rho_e error| 1.6e-3).
TEST(KalmanEstimator, FloatStaysConsistentOverALongNoisyRun) {
  SimVehicle sim;
  KalmanTractionEstimator<float> est(sim.float_config(0.001f), KalmanTuning<float>{});
  std::mt19937_64 rng(11);
  const KalmanTuning<float>& t = est.tuning();
  float worst = 0.0f;
  for (long i = 0; i <= 120000; ++i) {
    const Estimate<float> e = est.update(with_noise(sim.float_input(static_cast<double>(i) * kTs), t, rng));
    if (i < 1000) continue;
    ASSERT_TRUE(e.ok()) << i << " status " << e.status.bits();
    ASSERT_TRUE(std::isfinite(est.kappa_variance()) && est.kappa_variance() > 0.0f) << i;
    ASSERT_TRUE(est.rho_e_variance() > 0.0f) << i;
    worst = std::max(worst, std::fabs(e.rho_e - static_cast<float>(sim.rho_e)));
  }
  EXPECT_LT(worst, 3e-3f);
  EXPECT_EQ(est.changes(), 0);
}

TEST(KalmanEstimator, BadConfigurationsAndSignalsGiveAStatus) {
  const SimVehicle sim;
  {
    EstimatorConfig<double> c = sim.config(kTs);
    c.wheel[2].inertia = 0.0;  // no wheel dynamics: nothing to filter
    EXPECT_FALSE((KalmanTractionEstimator<double>(c, KalmanTuning<double>{}).configured()));
  }
  for (int field = 0; field < 4; ++field) {
    KalmanTuning<double> t;
    if (field == 0) t.speed_noise = 0.0;
    if (field == 1) t.mu_rate = kNaN;
    if (field == 2) t.change_window = 0.0;
    if (field == 3) t.rho_e_rate = -1.0;
    EXPECT_NE(check_kalman_tuning(t), Status::kOk) << field;
    KalmanTractionEstimator<double> est(sim.config(kTs), t);
    EXPECT_FALSE(est.configured()) << field;
    EXPECT_EQ(est.update(sim.input(0.0)).status, StatusSet(Status::kInvalidConfig)) << field;
  }
  KalmanTractionEstimator<double> est(sim.config(kTs), KalmanTuning<double>{});
  run_kalman(est, sim, 0.0, 1.0);
  EstimatorInput<double> in = sim.input(1.001);
  in.omega[1] = kNaN;
  EXPECT_EQ(est.update(in).status, StatusSet(Status::kBadSignal));
  in = sim.input(1.002);
  in.front_load[0] = 10.0;  // a lifted wheel
  EXPECT_EQ(est.update(in).status, StatusSet(Status::kBadLoad));
  // Both restart the filter: the next good sample warms up again.
  EXPECT_EQ(est.update(sim.input(1.003)).status, StatusSet(Status::kWarmingUp));
  SimVehicle still = sim;
  still.v0 = 0.0;
  for (double& s : still.slip) s = 0.0;
  KalmanTractionEstimator<double> standing(still.config(kTs), KalmanTuning<double>{});
  EXPECT_EQ(run_kalman(standing, still, 0.0, 0.5).status, StatusSet(Status::kStandstill));
}

}  // namespace
