// The closed loop: the slip controller holds its set-point, the paper's scenario goes
// through the paper's phases (collection at 10 %, planning from 5 s, a new set-point
// after each soil change), and the default tractor ploughs from firm onto soft soil.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "traction_source_paths.hpp"
#include "traction/runtime/generated_calibration.hpp"
#include "paper_model_family.hpp"
#include "traction/sim/plant.hpp"
#include "traction/sim/report.hpp"
#include "traction/sim/scenario.hpp"
#include "traction/sim/simulation.hpp"
#include "traction/sim/soil.hpp"

namespace {

using traction::sim::Scenario;

const traction::runtime::Family<double>& family() {
  static const auto f =
      traction::runtime::Family<double>::make(traction::sim::scenario_calibration(traction::sim::paper_scenario()));
  return f;
}

Scenario fixed(double setpoint, const char* soil, bool noise) {
  Scenario sc = traction::sim::paper_scenario();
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

// A phase whose ramp lasts until the next change has no settled window: its figures are
// missing with the reason, and the summary writes null, never 0.
TEST(SimLoop, APhaseThatNeverSettlesHasNoFiguresNotZeros) {
  Scenario sc = fixed(0.12, "I", false);
  sc.duration = 3.0;
  sc.schedule = {{0.0, "I", 0.0}, {1.0, "II", 1.0}, {2.0, "III", 0.0}};
  traction::sim::Study study;
  study.scenario = sc;
  study.run = traction::sim::run_scenario(sc, family());
  ASSERT_EQ(study.run.phases.size(), 3u);
  EXPECT_EQ(study.run.phases[0].settled.missing, "");
  EXPECT_EQ(study.run.phases[1].settled.missing,
            "no step of the run lies in the settled window [2, 2) s: the soil does not settle before the phase ends");
  EXPECT_EQ(study.run.phases[2].settled.missing, "");
  EXPECT_FALSE(study.run.phases[1].ideal_setpoint.has_value());
  traction::sim::SoilReport rep;
  rep.name = "II";
  rep.optimal = study.run.phases[1].settled;
  study.soils.push_back(rep);
  for (const traction::sim::PhaseResult& ph : study.run.phases)
    study.identification.push_back({traction::sim::EstimatorMethod::kButterworth,
                                    traction::runtime::Identification::kSinglePoint, ph});
  const nlohmann::json j = traction::sim::summary_json(study, {});
  const nlohmann::json& optimal = j["soils"]["II"]["optimal"];
  EXPECT_TRUE(optimal["s"].is_null());
  EXPECT_TRUE(optimal["eta_t"].is_null());
  EXPECT_EQ(optimal["missing"], study.run.phases[1].settled.missing);
  EXPECT_TRUE(j["identification_comparison"][1]["setpoint"].is_null());
  EXPECT_TRUE(j["identification_comparison"][1]["setpoint_error"].is_null());
  EXPECT_FALSE(j["identification_comparison"][0]["setpoint"].is_null());
  EXPECT_NE(traction::sim::summary_table(study).find("II   optimal       no figures: no step of the run"),
            std::string::npos);
}

TEST(SimLoop, SetpointHeldThroughSensorNoiseAndDelay) {
  const traction::sim::RunResult run = traction::sim::run_scenario(fixed(0.15, "II", true), family());
  EXPECT_NEAR(run.phases[0].settled.slip, 0.15, 2e-3);
}

TEST(SimLoop, ClosedLoopAtTheFullPowerSlipDrawsThePowerLimit) {
  Scenario sc = traction::sim::paper_scenario();
  const double s = traction::sim::full_power_slip(sc.plant, sc.soils.at("II"));
  sc = fixed(s, "II", false);
  const traction::sim::RunResult run = traction::sim::run_scenario(sc, family());
  EXPECT_NEAR(run.phases[0].settled.p_drive_kw, 80.0, 0.2);
  EXPECT_NEAR(run.phases[0].settled.slip, s, 1e-3);
}

TEST(SimLoop, PaperScenarioGoesThroughThePapersPhases) {
  const Scenario sc = traction::sim::paper_scenario();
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
  // A new set-point within 0.2 s of each soil change (measured 0, 0.09 and 0.10 s), and
  // slips near the paper's optima (13.9, 18.6, 20.5 %): within 2 points on soils I and III
  // (measured +1.4, -0.6). Soil II's +2.3 comes from the published rows themselves
  // (PublishedRowsPlaceSoilIIsOptimumAboveTheirs): within [2.0, 2.6]. The curve's NRMSE
  // below 3 % (measured 2.3, 2.3, 0.6 %).
  const double published[3] = {0.139, 0.186, 0.2053};
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(run.phases[i].update_delay.has_value()) << i;
    EXPECT_LT(*run.phases[i].update_delay, 0.2) << i;
    EXPECT_NEAR(run.phases[i].settled.slip, run.phases[i].settled.setpoint, 2e-3) << i;
    if (i == 1)
      EXPECT_NEAR(run.phases[i].settled.slip - published[i], 0.023, 0.003);
    else
      EXPECT_NEAR(run.phases[i].settled.slip, published[i], 0.02) << i;
    EXPECT_TRUE(run.phases[i].has_curve);
    EXPECT_LT(run.phases[i].nrmse_kappa, 0.03) << i;
  }
  EXPECT_TRUE(run.failures.empty());
}

// The paper's conventional and full-power rows: the slip at 10 % slip control and at the
// slip where the four drives draw the shared 80 kW, each a run on the soil from the start
// (10 s, settled over the last 2, as summary.json). Within 2 points of the published slip
// (measured 0.0 / 0.0 / 0.0 and +0.8 / -0.0), except soil III at full power, +8.6 points.
TEST(SimLoop, ConventionalAndFullPowerSlipsAreThePapersSaveSoilIIIAtFullPower) {
  const double full_power_published[3] = {0.165, 0.27, 0.47};
  const char* const soils[3] = {"I", "II", "III"};
  for (int i = 0; i < 3; ++i) {
    Scenario sc = fixed(0.1, soils[i], true);
    sc.duration = sc.report.reference_duration;
    sc.report.settle_window = traction::sim::paper_scenario().report.settle_window;
    const traction::sim::OperatingPoint ten = traction::sim::run_scenario(sc, family()).phases[0].settled;
    EXPECT_NEAR(ten.slip, 0.10, 0.002) << soils[i];
    const double s = traction::sim::full_power_slip(sc.plant, sc.soils.at(soils[i]));
    sc.supervisor.config.conventional_setpoint = s;
    const traction::sim::OperatingPoint full = traction::sim::run_scenario(sc, family()).phases[0].settled;
    EXPECT_NEAR(full.p_drive_kw, 80.0, 0.5) << soils[i];
    if (i == 2)
      EXPECT_NEAR(full.slip - full_power_published[i], 0.086, 0.003);
    else
      EXPECT_NEAR(full.slip, full_power_published[i], 0.02) << soils[i];
  }
}

// Soil III's full-power row against the paper's own equations: its kappa 0.23 and
// 3.11 ha/h (v = 1.728 m/s) give P_tr = kappa m g v = 24.9 kW at the 6.4 t the other eight
// rows imply, not the published 32.8 kW, so eta_t = P_tr / 80 kW = 0.312, not 0.41; and
// eta_t = kappa / (kappa + rho) (1 - s) with the rho = 0.095 of the soil's other two rows
// then puts the slip at 55.9 %, where the simulation's is (55.6 %), not at 47 %. The
// row's own (s, kappa, eta_t) need rho = 0.067.
TEST(SimLoop, SoilIIIsFullPowerRowContradictsTheSoilsOtherRows) {
  const auto& rows = traction::sim::published_rows();
  const auto row = [&](const char* control) { return traction::sim::published_row(rows, "III", control); };
  const double m = traction::sim::paper_scenario().plant.vehicle.mass, g = 9.80665;
  const traction::sim::PublishedRow& full = row("full_power");
  const double v = full.productivity_ha_h * 1e4 / 3600.0 / 5.0;
  const double p_tr_kw = full.kappa * m * g * v / 1e3;
  EXPECT_NEAR(p_tr_kw, 24.9, 0.1);
  const auto rho_of = [](const traction::sim::PublishedRow& r) { return r.kappa * (1.0 - r.slip) / r.eta_t - r.kappa; };
  const double rho = 0.5 * (rho_of(row("conventional")) + rho_of(row("optimal")));
  EXPECT_NEAR(rho, 0.095, 0.001);
  EXPECT_NEAR(rho_of(full), 0.067, 0.001);
  const double slip = 1.0 - (p_tr_kw / 80.0) * (full.kappa + rho) / full.kappa;
  EXPECT_NEAR(slip, 0.559, 0.002);
  const Scenario sc = traction::sim::paper_scenario();
  EXPECT_NEAR(traction::sim::full_power_slip(sc.plant, sc.soils.at("III")), slip, 0.005);
}

// Soil II's optimal row against the published rows: stationarity of
// J = sigma kappa + (1 - sigma) eta_t at the published 18.6 % needs kappa's slope there to
// be 0.687 with the soil's rho (0.702 with the optimal row's own), while the chord to the
// 27 % row rises at 0.714; a concave curve (the paper's model, eq. 17) is at least as steep
// at 18.6 % as that chord, so J still rises there and its optimum lies above. The fitted
// curve's optimum is 21.75 %; only at the edge of the rows' rounding (kappa 0.33 read as
// at most 0.328) could a curve, straight from 18.6 to 27 %, have it at 18.6 %.
TEST(SimLoop, PublishedRowsPlaceSoilIIsOptimumAboveTheirs) {
  const auto& rows = traction::sim::published_rows();
  const traction::sim::PublishedRow& opt = traction::sim::published_row(rows, "II", "optimal");
  const traction::sim::PublishedRow& full = traction::sim::published_row(rows, "II", "full_power");
  const traction::sim::SoilFit fit = traction::sim::fit_published_soil(rows, "II", 0.04);
  const double sigma = 0.25;
  const auto needed_slope = [&](double rho) {
    const double k = opt.kappa, s = opt.slip;
    return (1.0 - sigma) * k / (k + rho) / (sigma + (1.0 - sigma) * rho * (1.0 - s) / ((k + rho) * (k + rho)));
  };
  const double chord = (full.kappa - opt.kappa) / (full.slip - opt.slip);
  EXPECT_NEAR(chord, 0.714, 0.001);
  EXPECT_NEAR(needed_slope(fit.rho), 0.687, 0.001);
  EXPECT_NEAR(needed_slope(opt.kappa * (1.0 - opt.slip) / opt.eta_t - opt.kappa), 0.702, 0.001);
  EXPECT_LT(needed_slope(fit.rho), chord);
  EXPECT_NEAR(fit.optimal_slip, 0.2175, 5e-4);
}

// The window identification in the closed loop, with ten times the paper scenario's sensor
// noise: at the end of each soil the set-point is within 0.15 points of what a perfect
// estimate gives with the family (the curve through the true point at the settled slip,
// computed by the look-up on the true curve), with no false re-plan; the paper's single
// point, in the same loop, is further off (measured: 2.0 points on soil III).
TEST(SimLoop, WindowIdentificationReachesThePerfectEstimatesSetpoint) {
  Scenario sc = traction::sim::paper_scenario();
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
        EXPECT_LT(*ph.update_delay, 1.0) << ph.soil;  // measured 0, 0.9 and 0.9 s
      }
    }
    EXPECT_TRUE(run.failures.empty());
  }
  EXPECT_LT(worst[1], 0.0015);
  EXPECT_GT(worst[0], 3.0 * worst[1]);
}

// The change detection does not depend on the estimator: in the paper's scenario every
// estimator x identification re-plans after each soil change (within 0.1 s with the
// single point, 1.01 s with the window), without false re-plans, and ends each soil near
// what a perfect estimate gives with the family. Measured: set-point at most 0.20 points
// from the perfect estimate's (Butterworth, single point, soil III), curve NRMSE at most
// 0.94 points above its NRMSE (Kalman, single point, soil II).
TEST(SimLoop, EveryEstimatorAndIdentificationReplansAfterEverySoilChange) {
  for (const auto method : {traction::sim::EstimatorMethod::kButterworth, traction::sim::EstimatorMethod::kKalman}) {
    for (const auto mode :
         {traction::runtime::Identification::kSinglePoint, traction::runtime::Identification::kWindow}) {
      Scenario sc = traction::sim::paper_scenario();
      sc.estimator.method = method;
      sc.supervisor.config.identification = mode;
      const traction::sim::RunResult run = traction::sim::run_scenario(sc, family());
      ASSERT_EQ(run.phases.size(), 3u);
      for (const traction::sim::PhaseResult& ph : run.phases) {
        const std::string which = std::string(traction::sim::estimator_method_name(method)) + " " +
                                  traction::runtime::identification_name(mode) + " soil " + ph.soil;
        ASSERT_TRUE(ph.update_delay.has_value()) << which;
        EXPECT_LT(*ph.update_delay, 1.2) << which;
        EXPECT_EQ(ph.replans, 0) << which;
        ASSERT_TRUE(ph.ideal_setpoint.has_value() && ph.ideal_nrmse.has_value() && ph.has_curve) << which;
        EXPECT_LT(std::fabs(ph.settled.setpoint - *ph.ideal_setpoint), 0.003) << which;
        EXPECT_LT(ph.nrmse_kappa, *ph.ideal_nrmse + 0.0125) << which;
      }
      EXPECT_TRUE(run.failures.empty());
    }
  }
}

// The Kalman estimator in the paper's loop (default noise): away from the soil changes
// its rho_e and kappa follow the plant's to within the sensor noise's share (trace rows
// with a valid estimate, from 1 s after collection and after each change; measured RMS
// 3.6e-4 for rho_e, 1.1e-3 for kappa), and the window supervisor on it reaches the perfect
// estimate's set-point without false re-plans.
TEST(SimLoop, KalmanEstimatorTracksTheTruthAndTheWindowPlansOnIt) {
  Scenario sc = traction::sim::paper_scenario();
  sc.estimator.method = traction::sim::EstimatorMethod::kKalman;
  sc.supervisor.config.identification = traction::runtime::Identification::kWindow;
  const traction::sim::RunResult run = traction::sim::run_scenario(sc, family());
  double rho_se = 0.0, kappa_se = 0.0;
  long n = 0;
  for (const traction::sim::TraceRow& r : run.trace) {
    const bool settled = (r.time > 6.0 && r.time < 16.0) || (r.time > 17.0 && r.time < 29.0) || r.time > 30.0;
    if (!settled || !r.estimate_valid) continue;
    rho_se += (r.rho_e_estimated - r.rho_e) * (r.rho_e_estimated - r.rho_e);
    kappa_se += (r.kappa_estimated - r.kappa) * (r.kappa_estimated - r.kappa);
    ++n;
  }
  ASSERT_GT(n, 3000);
  EXPECT_LT(std::sqrt(rho_se / static_cast<double>(n)), 1e-3);
  EXPECT_LT(std::sqrt(kappa_se / static_cast<double>(n)), 3e-3);
  ASSERT_EQ(run.phases.size(), 3u);
  for (const traction::sim::PhaseResult& ph : run.phases) {
    ASSERT_TRUE(ph.ideal_setpoint.has_value()) << ph.soil;
    EXPECT_LT(std::fabs(ph.settled.setpoint - *ph.ideal_setpoint), 0.0015) << ph.soil;
    EXPECT_EQ(ph.replans, 0) << ph.soil;
  }
}

// The default scenario: the 6.5 t tractor with a 6-bottom plough at 22 cm on the ASABE
// D497 plant and the firmware's table, 1000 -> 800 -> 700 kPa at 16 and 29 s. The drive
// train has power to spare at the set-point on every soil, so the slip controller holds
// the set-point; the soils stay inside the table (every look-up at the optimum is ok), and
// the steps move kappa at the held slip by less than delta_kappa, so the single-point
// supervisor keeps the firm soil's curve, and plans on it with the rho_e(s) it measures on
// each soil (supervisor.rho_e_slope). Measured: set-points 15.15 / 14.35 / 14.51 % (the
// plant's optima 15.23 / 15.39 / 15.51 %), the slip at them, full-power slips
// 17.4 / 18.5 / 19.5 %, no time at the power limit.
TEST(SimLoop, DefaultTractorHoldsItsSetpointBelowThePowerLimitOnEverySoil) {
  const Scenario sc = traction::sim::default_scenario();
  const auto& table = traction::testing::paper_model_family();
  const traction::sim::RunResult run = traction::sim::run_scenario(sc, table);
  ASSERT_EQ(run.phases.size(), 3u);
  struct Expected {
    const char* soil;
    double setpoint, full_power, kappa;
  };
  const Expected expected[3] = {
      {"firm", 0.1515, 0.174, 0.545}, {"medium", 0.1435, 0.185, 0.509}, {"soft", 0.1451, 0.195, 0.494}};
  for (int i = 0; i < 3; ++i) {
    const traction::sim::PhaseResult& ph = run.phases[static_cast<std::size_t>(i)];
    EXPECT_EQ(ph.soil, expected[i].soil);
    EXPECT_NEAR(ph.settled.setpoint, expected[i].setpoint, 1e-3) << ph.soil;
    EXPECT_NEAR(ph.settled.slip, ph.settled.setpoint, 1e-3) << ph.soil;  // in control
    EXPECT_NEAR(ph.settled.kappa, expected[i].kappa, 3e-3) << ph.soil;
    const double full_power = traction::sim::full_power_slip(sc.plant, sc.soils.at(ph.soil));
    EXPECT_NEAR(full_power, expected[i].full_power, 2e-3) << ph.soil;
    EXPECT_GT(full_power, ph.settled.setpoint + 0.008) << ph.soil;  // power to spare
    EXPECT_LT(ph.power_limited_s, 0.05) << ph.soil;
    EXPECT_EQ(ph.replans, 0) << ph.soil;
  }
  ASSERT_TRUE(run.phases[0].update_delay.has_value());
  EXPECT_FALSE(run.phases[1].update_delay.has_value());
  EXPECT_FALSE(run.phases[2].update_delay.has_value());
  // The softer the soil, the less the tyres pull at the same slip and the slower the plough goes.
  EXPECT_GT(run.phases[0].settled.kappa, run.phases[1].settled.kappa + 0.01);
  EXPECT_GT(run.phases[1].settled.kappa, run.phases[2].settled.kappa + 0.01);
  EXPECT_GT(run.phases[0].settled.speed, run.phases[2].settled.speed + 0.2);
  // The summary says that the steps were not re-planned, and why.
  traction::sim::Study study;
  study.scenario = sc;
  study.run = run;
  const std::string summary = traction::sim::summary_table(study);
  EXPECT_NE(summary.find("soil medium: not re-planned after the change from firm: kappa at the held slip moved by 0.03"),
            std::string::npos)
      << summary;
  EXPECT_NE(summary.find("soil soft: not re-planned after the change from medium"), std::string::npos);
  EXPECT_EQ(summary.find("power limit"), std::string::npos);
}

// The 4-bottom scenario, 1200 -> 700 -> 400 kPa, planning with rho_e(s): the single-point
// supervisor does not see the step onto 700 kPa (kappa moves by 0.012 < delta_kappa), and
// after each step rho_e settles while the slip moves. A line fitted across either would
// take the soil's rho_e step for growth with slip (slopes of 0.3-0.9 against the plant's
// 0.08-0.15), put its rho_e at s = 0 below 0 and fail the look-up (out_of_range). Measured:
// no failed update; set-points 14.90 and 17.10 % against the plant's optima 15.51 and
// 16.58 % (the look-up at both optima is ok), with each estimator and identification
// within 0.92 points (the firm soil's first look-up fails above the table: the probe).
// Those figures are the paper model's table's; the built-in table (the default's, the
// linear model) has no failed update after the change either: set-points 15.08 and
// 17.61 %, within 1.03 points with each estimator and identification (the worst the
// Butterworth chain's single point on 400 kPa; the others within 0.73).
TEST(SimLoop, RhoESlopeLineRestartsAtASoilChangeTheSupervisorDoesNotSee) {
  const Scenario base = traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/tractor_6t5_4bottom.json");
  ASSERT_TRUE(base.supervisor.rho_e_slope);
  const auto builtin = traction::runtime::Family<double>::make(traction::runtime::generated_calibration<double>());
  struct Table {
    const traction::runtime::Family<double>* family;
    double measured[2], bound;
  };
  for (const Table t : {Table{&traction::testing::paper_model_family(), {0.1490, 0.1710}, 0.0095},
                        Table{&builtin, {0.1508, 0.1761}, 0.011}}) {
    for (const auto method : {traction::sim::EstimatorMethod::kButterworth, traction::sim::EstimatorMethod::kKalman}) {
      for (const auto mode : {traction::runtime::Identification::kSinglePoint, traction::runtime::Identification::kWindow}) {
        Scenario sc = base;
        sc.estimator.method = method;
        sc.supervisor.config.identification = mode;
        const traction::sim::RunResult run = traction::sim::run_scenario(sc, *t.family);
        ASSERT_EQ(run.phases.size(), 3u);
        for (const traction::sim::FailedUpdate& f : run.failures)  // firm's first look-up is above the table
          EXPECT_LT(f.time, run.phases[1].begin) << traction::runtime::status_name(f.status);
        for (int i = 1; i < 3; ++i) {
          const traction::sim::PhaseResult& ph = run.phases[static_cast<std::size_t>(i)];
          EXPECT_LT(std::fabs(ph.settled.setpoint - ph.true_optimum), t.bound) << ph.soil << " " << ph.settled.setpoint;
          if (method == traction::sim::EstimatorMethod::kButterworth &&
              mode == traction::runtime::Identification::kSinglePoint) {
            EXPECT_NEAR(ph.settled.setpoint, t.measured[i - 1], 1e-3) << ph.soil;
          }
        }
      }
    }
  }
}

}  // namespace
