// The streaming estimator against a tractor simulated forwards from the dynamics
// (vehicle_sim.hpp): noiseless steady states and constant accelerations must return
// the true mu_j, rho_e and kappa, and every kind of bad input a status.

#include "traction/runtime/estimator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vehicle_sim.hpp"

namespace {

using namespace traction::runtime;
using traction::test::SimVehicle;

constexpr double kTs = 0.001;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Runs the estimator over [0, duration] and returns the last estimate.
Estimate<double> run(const SimVehicle& sim, double duration) {
  TractionEstimator<double> est(sim.config(kTs));
  EXPECT_TRUE(est.configured());
  Estimate<double> e{};
  const long n = std::lround(duration / kTs);
  for (long i = 0; i <= n; ++i) e = est.update(sim.input(static_cast<double>(i) * kTs));
  return e;
}

void expect_truth(const SimVehicle& sim, const Estimate<double>& e, double tol) {
  traction::test::expect_truth(sim, e, tol, tol);
}

TEST(Estimator, NoiselessSteadyStateReturnsTheTruth) {
  const SimVehicle sim;
  expect_truth(sim, run(sim, 0.5), 1e-12);
  // kappa by eq. (15) is also mu - rho_e averaged with the load over m g.
  EXPECT_NEAR(sim.kappa(), sim.traction() / (sim.mass * sim.gravity) - sim.rho_e, 0.0);
}

TEST(Estimator, ConstantAccelerationReturnsTheTruth) {
  SimVehicle sim;
  sim.accel = 0.6;  // 2 m/s to 3.8 m/s in 3 s; wheel speeds ramp, torques carry J w'
  // The slowest filter pole decays at w_c / (2 Q_1) = 12 /s: exp(-36) after 3 s.
  expect_truth(sim, run(sim, 3.0), 1e-9);
}

TEST(Estimator, BrakingSlipIsNegativeAndStillExact) {
  SimVehicle sim;
  for (int j = 0; j < 4; ++j) {
    sim.slip[j] = -0.05 - 0.01 * j;
    sim.mu[j] = -0.2;
  }
  sim.rho_e = 0.1;
  sim.accel = -0.3;
  const Estimate<double> e = run(sim, 3.0);
  expect_truth(sim, e, 1e-9);
  EXPECT_LT(e.slip, 0.0);
}

TEST(Estimator, SlopeAndVerticalSignalsEnterTheBalances) {
  SimVehicle sim;
  sim.pitch = 0.08;
  sim.accel_z = 0.3;
  sim.draft_vertical = 6000.0;
  expect_truth(sim, run(sim, 0.5), 1e-12);
}

TEST(Estimator, FloatMatchesTheTruthToSinglePrecision) {
  SimVehicle sim;
  sim.accel = 0.5;
  TractionEstimator<float> est(sim.float_config(0.001f));
  ASSERT_TRUE(est.configured());
  Estimate<float> e{};
  for (int i = 0; i <= 3000; ++i) e = est.update(sim.float_input(i * kTs));
  ASSERT_TRUE(e.ok());
  // dv/dt is the worst-conditioned term: one float ulp of v = 3.5 m/s over T_s is
  // 2.4e-4 m/s^2. Measured on this case: mu 4e-7, rho_e and kappa 4e-6.
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(e.mu[j], sim.mu[j], 5e-6) << j;
  EXPECT_NEAR(e.rho_e, sim.rho_e, 3e-5);
  EXPECT_NEAR(e.kappa, sim.kappa(), 3e-5);
  EXPECT_NEAR(e.slip, sim.vehicle_slip(), 1e-5);
}

TEST(Estimator, WarmsUpForTwoCutoffPeriodsAfterEachRestart) {
  const SimVehicle sim;
  TractionEstimator<double> est(sim.config(kTs));
  ASSERT_EQ(est.settle_samples(), 400);  // 2 / 5 Hz at 1 kHz
  for (int i = 0; i < 400; ++i) ASSERT_EQ(est.update(sim.input(0.0)).status, StatusSet(Status::kWarmingUp)) << i;
  EXPECT_TRUE(est.update(sim.input(0.0)).ok());
  est.reset();  // e.g. a gap in the time stamps
  EXPECT_EQ(est.update(sim.input(0.0)).status, StatusSet(Status::kWarmingUp));
}

TEST(Estimator, BadConfigurationsAreRejected) {
  const SimVehicle sim;
  auto expect_bad = [](const EstimatorConfig<double>& c) {
    TractionEstimator<double> est(c);
    EXPECT_FALSE(est.configured());
    EXPECT_EQ(est.update(SimVehicle().input(0.0)).status, StatusSet(Status::kInvalidConfig));
  };
  EstimatorConfig<double> c = sim.config(kTs);
  expect_bad(EstimatorConfig<double>{});
  c.sample_time = 0.2;  // 5 Hz is Nyquist at 10 Hz sampling
  expect_bad(c);
  c = sim.config(kTs);
  c.mass = -1.0;
  expect_bad(c);
  c = sim.config(kTs);
  c.wheel[2].tyre.pressure = 0.0;
  expect_bad(c);
  c = sim.config(kTs);
  c.wheel[1].inertia = kNaN;
  expect_bad(c);
  c = sim.config(kTs);
  c.wheel[0].rho_i = -0.01;
  expect_bad(c);
  c = sim.config(kTs);
  c.standstill_speed = 0.0;
  expect_bad(c);
  c = sim.config(kTs);
  c.cutoff_hz = kNaN;
  expect_bad(c);
  c = sim.config(kTs);
  c.limits.torque = 0.0;
  expect_bad(c);
  c = sim.config(kTs);
  c.settle_time = 1e12;
  expect_bad(c);
}

// Runs a settled estimator, then one sample modified by `spoil`.
template <typename Spoil>
Estimate<double> after_one_bad_sample(Spoil spoil, TractionEstimator<double>* est_out = nullptr) {
  const SimVehicle sim;
  TractionEstimator<double> local(sim.config(kTs));
  TractionEstimator<double>& est = est_out ? *est_out : local;
  for (int i = 0; i < 500; ++i) est.update(sim.input(i * kTs));
  EstimatorInput<double> in = sim.input(0.5);
  spoil(in);
  return est.update(in);
}

TEST(Estimator, NonFiniteOrImplausibleSignalsRestartTheFilters) {
  const double inf = std::numeric_limits<double>::infinity();
  const auto invalid = [](const Estimate<double>& e) {
    return e.status == StatusSet(Status::kBadSignal) && e.kappa == 0.0 && e.mu[0] == 0.0;
  };
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.speed = kNaN; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.omega[3] = kNaN; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([&](auto& in) { in.torque[1] = -inf; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.front_load[0] = kNaN; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.draft = kNaN; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.draft_vertical = kNaN; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.accel_z = kNaN; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.pitch = kNaN; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.speed = 100.0; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.omega[0] = 1000.0; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.torque[0] = 2e6; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.draft = -2e7; })));
  EXPECT_TRUE(invalid(after_one_bad_sample([](auto& in) { in.pitch = 1.0; })));

  // The next good sample restarts the filters from scratch.
  const SimVehicle sim;
  TractionEstimator<double> est(sim.config(kTs));
  after_one_bad_sample([](auto& in) { in.speed = kNaN; }, &est);
  EXPECT_EQ(est.update(sim.input(0.501)).status, StatusSet(Status::kWarmingUp));
}

TEST(Estimator, LiftedWheelsAndLoadFaultsGiveNoEstimate) {
  EXPECT_EQ(after_one_bad_sample([](auto& in) { in.front_load[1] = 0.0; }).status, StatusSet(Status::kBadLoad));
  EXPECT_EQ(after_one_bad_sample([](auto& in) { in.front_load[0] = -500.0; }).status, StatusSet(Status::kBadLoad));
  // The filters restart after a load fault: their state holds the faulty samples.
  {
    const SimVehicle good;
    TractionEstimator<double> est(good.config(kTs));
    after_one_bad_sample([](auto& in) { in.front_load[0] = 0.0; }, &est);
    EXPECT_EQ(est.update(good.input(0.501)).status, StatusSet(Status::kWarmingUp));
  }
  SimVehicle sim;
  sim.front_load[0] = 50.0;  // below min_load = 100 N
  EXPECT_EQ(run(sim, 0.5).status, StatusSet(Status::kBadLoad));
  sim.front_load[0] = sim.front_load[1] = 40000.0;  // front heavier than the tractor
  EXPECT_EQ(run(sim, 0.5).status, StatusSet(Status::kBadLoad));
}

TEST(Estimator, StandstillAndReversingGiveNoEstimate) {
  SimVehicle sim;
  sim.v0 = 0.0;
  Estimate<double> e = run(sim, 0.5);
  EXPECT_EQ(e.status, StatusSet(Status::kStandstill));
  EXPECT_EQ(e.kappa, 0.0);
  sim.v0 = -2.0;  // reversing: both speeds negative
  EXPECT_EQ(run(sim, 0.5).status, StatusSet(Status::kOppositeDirection));
  sim.v0 = 2.0;
  const Estimate<double> against = after_one_bad_sample([](auto& in) {
    in.omega[2] = -in.omega[2];  // one sample does not flip the filtered wheel speed
  });
  EXPECT_TRUE(against.ok());
  {
    TractionEstimator<double> est(sim.config(kTs));
    for (int i = 0; i < 500; ++i) {
      EstimatorInput<double> in = sim.input(i * kTs);
      in.omega[2] = -in.omega[2];
      e = est.update(in);
    }
    EXPECT_EQ(e.status, StatusSet(Status::kOppositeDirection));
  }
  // A wheel spinning while the tractor stands is slip 1, a valid operating point.
  sim.v0 = 0.0;
  TractionEstimator<double> est(sim.config(kTs));
  EstimatorInput<double> in = sim.input(0.0);
  in.omega[0] = 3.0;
  for (int i = 0; i < 500; ++i) e = est.update(in);
  EXPECT_EQ(e.status, StatusSet(Status::kStandstill));  // the other wheels stand still
  for (double& w : in.omega) w = 3.0;
  for (int i = 0; i < 500; ++i) e = est.update(in);
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e.slip, 1.0);
}

TEST(Estimator, StatusSetHoldsEveryReason) {
  StatusSet set;
  EXPECT_TRUE(set.ok());
  EXPECT_TRUE(set.has(Status::kOk));
  EXPECT_EQ(set.first(), Status::kOk);
  set.add(Status::kBadLoad);
  set.add(Status::kStandstill);
  set.add(Status::kOk);  // adds nothing
  EXPECT_FALSE(set.ok());
  EXPECT_FALSE(set.has(Status::kOk));
  EXPECT_TRUE(set.has(Status::kBadLoad));
  EXPECT_TRUE(set.has(Status::kStandstill));
  EXPECT_FALSE(set.has(Status::kWarmingUp));
  EXPECT_EQ(set.first(), Status::kStandstill);  // the smaller value
  EXPECT_NE(set, StatusSet(Status::kBadLoad));
}

TEST(Estimator, StatusNamesAreStableAndDistinct) {
  EXPECT_STREQ(status_name(Status::kStandstill), "standstill");
  EXPECT_STREQ(status_name(Status::kBadLoad), "bad_load");
  for (int i = 0; i < kStatusCount; ++i) {
    const Status si = static_cast<Status>(i);
    EXPECT_STRNE(status_name(si), "unknown") << i;
    EXPECT_STRNE(status_message(si), "unknown status") << i;
    for (int j = 0; j < i; ++j) EXPECT_STRNE(status_name(si), status_name(static_cast<Status>(j))) << i << " " << j;
  }
  EXPECT_STREQ(status_name(static_cast<Status>(kStatusCount)), "unknown");
}

}  // namespace
