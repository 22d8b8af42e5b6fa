// The closed loop: the slip controller holds its set-point, and the default scenario
// goes through the paper's phases (collection at 10 %, planning from 5 s, a new
// set-point after each soil change).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "traction/sim/scenario.hpp"
#include "traction/sim/simulation.hpp"

namespace {

using traction::sim::Scenario;

const traction::runtime::Family<double>& family() {
  static const auto f =
      traction::runtime::Family<double>::make(traction::sim::scenario_calibration(traction::sim::default_scenario()));
  return f;
}

Scenario fixed(double setpoint, const char* soil, bool noise) {
  Scenario sc = traction::sim::default_scenario();
  sc.duration = 4.0;
  sc.schedule = {{0.0, soil, 0.0}};
  sc.supervisor.enabled = false;
  sc.supervisor.config.conventional_setpoint = setpoint;
  sc.report.settle_window = 1.0;
  if (!noise) sc.sensors = traction::sim::SensorSpec{{0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}};
  return sc;
}

TEST(SimLoop, SteadyStateSlipEqualsTheSetpoint) {
  // Started at 10 %, stepped to the set-point by the controller: after 3 s the slip is
  // the set-point, and the operating point the closed form's.
  for (const char* soil : {"I", "III"}) {
    Scenario sc = fixed(0.1, soil, false);
    sc.supervisor.config.conventional_setpoint = 0.1;
    const traction::sim::RunResult start = traction::sim::run_scenario(sc, family());
    EXPECT_NEAR(start.phases[0].settled.slip, 0.1, 1e-6) << soil;

    // 14 %: below the slip at which either soil runs out of the 80 kW.
    sc = fixed(0.14, soil, false);
    const traction::sim::RunResult run = traction::sim::run_scenario(sc, family());
    const traction::sim::OperatingPoint& op = run.phases[0].settled;
    EXPECT_NEAR(op.slip, 0.14, 1e-4) << soil;
    const traction::sim::SteadyState ss = traction::sim::steady_state(sc.plant, sc.soils.at(soil), 0.14);
    EXPECT_NEAR(op.speed, ss.v, 2e-3 * ss.v) << soil;
    EXPECT_NEAR(op.eta_t, ss.eta_t, 2e-3) << soil;
  }
}

TEST(SimLoop, SetpointHeldThroughSensorNoiseAndDelay) {
  const traction::sim::RunResult run = traction::sim::run_scenario(fixed(0.15, "II", true), family());
  EXPECT_NEAR(run.phases[0].settled.slip, 0.15, 2e-3);
}

TEST(SimLoop, ClosedLoopAtTheFullPowerSlipDrawsThePowerLimit) {
  Scenario sc = traction::sim::default_scenario();
  const double s = traction::sim::full_power_slip(sc.plant, sc.soils.at("II"));
  sc = fixed(s, "II", false);
  const traction::sim::RunResult run = traction::sim::run_scenario(sc, family());
  EXPECT_NEAR(run.phases[0].settled.p_drive_kw, 80.0, 0.2);
  EXPECT_NEAR(run.phases[0].settled.slip, s, 1e-3);
}

TEST(SimLoop, DefaultScenarioGoesThroughThePapersPhases) {
  const Scenario sc = traction::sim::default_scenario();
  const traction::sim::RunResult run = traction::sim::run_scenario(sc, family());
  for (const traction::sim::TraceRow& r : run.trace) {
    if (r.time < 5.0 - 1e-9) {
      EXPECT_EQ(r.phase, traction::runtime::Phase::kCollecting);
      EXPECT_EQ(r.setpoint, 0.1);
    }
    const char* soil = r.time < 16.0 ? "I" : r.time < 29.0 ? "II" : "III";
    EXPECT_EQ(run.soil_names[static_cast<std::size_t>(r.soil)], soil);
  }
  ASSERT_GE(run.updates.size(), 3u);
  EXPECT_GE(run.updates.front().time, 5.0);
  EXPECT_LT(run.updates.front().time, 5.5);
  ASSERT_EQ(run.phases.size(), 3u);
  // A new set-point within 1.5 s of each soil change, and slips near the paper's
  // optima (13.9, 18.6, 20.5 %): within 2.5 points, see docs/online.md for the deltas.
  const double published[3] = {0.139, 0.186, 0.2053};
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(run.phases[i].update_delay.has_value()) << i;
    EXPECT_LT(*run.phases[i].update_delay, 1.5) << i;
    EXPECT_NEAR(run.phases[i].settled.slip, run.phases[i].settled.setpoint, 2e-3) << i;
    EXPECT_NEAR(run.phases[i].settled.slip, published[i], 0.025) << i;
    EXPECT_TRUE(run.phases[i].has_curve);
    EXPECT_LT(run.phases[i].nrmse_kappa, 0.05) << i;
  }
  EXPECT_TRUE(run.failures.empty());
}

// The window identification in the closed loop, with ten times the default sensor
// noise: at the end of each soil the set-point is within 0.15 points of what a perfect
// estimate gives with the family (the curve through the true point at the settled slip,
// computed by the look-up on the true curve), with no false re-plan; the paper's single
// point, in the same loop, is further off (measured: 2.0 points on soil III).
TEST(SimLoop, WindowIdentificationReachesThePerfectEstimatesSetpoint) {
  Scenario sc = traction::sim::default_scenario();
  for (traction::sim::ChannelSpec* c : {&sc.sensors.speed, &sc.sensors.wheel_speed, &sc.sensors.torque,
                                        &sc.sensors.load, &sc.sensors.draft})
    c->noise *= 10.0;
  double worst[2] = {0.0, 0.0};
  for (const auto mode : {traction::runtime::Identification::kSinglePoint, traction::runtime::Identification::kWindow}) {
    const int m = mode == traction::runtime::Identification::kWindow ? 1 : 0;
    sc.supervisor.config.identification = mode;
    const traction::sim::RunResult run = traction::sim::run_scenario(sc, family());
    ASSERT_EQ(run.phases.size(), 3u);
    for (const traction::sim::PhaseResult& ph : run.phases) {
      ASSERT_TRUE(ph.ideal_setpoint.has_value()) << ph.soil;
      worst[m] = std::max(worst[m], std::fabs(ph.settled.setpoint - *ph.ideal_setpoint));
      if (m == 1) {
        EXPECT_EQ(ph.replans, 0) << ph.soil;
        ASSERT_TRUE(ph.update_delay.has_value());
        EXPECT_LT(*ph.update_delay, 1.5) << ph.soil;
      }
    }
    EXPECT_TRUE(run.failures.empty());
  }
  EXPECT_LT(worst[1], 0.0015);
  EXPECT_GT(worst[0], 3.0 * worst[1]);
}

}  // namespace
