// Scenario files: the built-in default and paper scenarios, the base a file is merged
// over, the round trip, and one message per kind of bad input naming the file and the
// key. Also where the paper scenario's numbers come from: the soil fits and the mass
// implied by the published rows.

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "traction_source_paths.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/io/errors.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/sim/scenario.hpp"
#include "traction/sim/soil.hpp"

namespace {

using traction::sim::parse_scenario;

std::string error_of(const std::string& json) {
  try {
    parse_scenario(json, "bad.json");
  } catch (const traction::io::InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(SimScenario, PaperScenarioIsThePapersStudy) {
  const traction::sim::Scenario sc = traction::sim::paper_scenario();
  EXPECT_EQ(sc.base, traction::sim::ScenarioBase::kPaper);
  EXPECT_EQ(sc.plant.traction, traction::sim::TractionModel::kFamily);
  EXPECT_EQ(sc.duration, 40.0);
  EXPECT_EQ(sc.time_step, 0.001);
  ASSERT_EQ(sc.schedule.size(), 3u);
  EXPECT_EQ(sc.schedule[1].time, 16.0);
  EXPECT_EQ(sc.schedule[1].soil, "II");
  EXPECT_EQ(sc.schedule[2].time, 29.0);
  EXPECT_EQ(sc.schedule[2].soil, "III");
  EXPECT_EQ(sc.supervisor.config.sigma, 0.25);
  EXPECT_EQ(sc.supervisor.config.delta_kappa, 0.075);
  EXPECT_EQ(sc.supervisor.config.collection_time, 5.0);
  EXPECT_EQ(sc.supervisor.config.conventional_setpoint, 0.1);
  EXPECT_EQ(sc.plant.drive.power_limit, 80e3);
}

// The default: the 6.5 t four-wheel-drive tractor with a 6-bottom moldboard plough on
// the ASABE D497 plant (docs/online.md gives each value's source), from firm onto medium
// and soft soil, with the firmware's table.
TEST(SimScenario, DefaultIsTheTractorWithItsPlough) {
  const traction::sim::Scenario sc = traction::sim::default_scenario();
  EXPECT_EQ(sc.base, traction::sim::ScenarioBase::kDefault);
  EXPECT_EQ(sc.plant.traction, traction::sim::TractionModel::kAsabeD497);
  EXPECT_EQ(sc.plant.vehicle.mass, 6500.0);
  EXPECT_EQ(sc.plant.vehicle.front_share, 0.4);
  EXPECT_EQ(sc.plant.tyre.tyre.r0, 0.8);
  EXPECT_EQ(sc.plant.tyre.inertia, 100.0);
  EXPECT_EQ(sc.plant.drive.power_limit, 120e3);
  EXPECT_EQ(sc.plant.implement.a, 652.0);  // ASABE D497, moldboard plough
  EXPECT_EQ(sc.plant.implement.b, 0.0);
  EXPECT_EQ(sc.plant.implement.c, 5.1);
  EXPECT_EQ(sc.plant.implement.width, 2.4);  // 6 bottoms of 0.4 m
  EXPECT_EQ(sc.plant.implement.depth, 0.22);
  EXPECT_EQ(sc.family.source, traction::sim::FamilySource::kGenerated);
  ASSERT_EQ(sc.schedule.size(), 3u);
  EXPECT_EQ(sc.soils.size(), 3u);  // the paper's soils are not merged in
  for (const auto& [name, kpa] : {std::pair<const char*, double>{"firm", 1000e3}, {"medium", 800e3}, {"soft", 700e3}}) {
    EXPECT_EQ(sc.soils.at(name).cone_index, kpa) << name;
    EXPECT_EQ(sc.soils.at(name).draft_factor, 0.7) << name;  // F_i of a medium texture
  }
  EXPECT_EQ(sc.schedule[1].soil, "medium");
  EXPECT_EQ(sc.schedule[2].soil, "soft");
  // The file that holds it is the default: read over the default, it is the same.
  const traction::sim::Scenario file =
      traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/tractor_6t5.json");
  EXPECT_EQ(traction::sim::scenario_json(file), traction::sim::scenario_json(sc));
  EXPECT_EQ(traction::sim::scenario_json(traction::sim::load_scenario("default")), traction::sim::scenario_json(sc));
}

// "base" chooses the built-in scenario a file is merged over; the paper's by name and by
// its file are the same scenario.
TEST(SimScenario, BaseChoosesTheScenarioAFileIsMergedOver) {
  const traction::sim::Scenario paper = parse_scenario(R"({"base": "paper", "duration": 30})", "p.json");
  EXPECT_EQ(paper.plant.vehicle.mass, 6400.0);
  EXPECT_EQ(paper.duration, 30.0);
  EXPECT_EQ(paper.soils.count("I"), 1u);
  EXPECT_EQ(paper.soils.count("firm"), 0u);
  const nlohmann::json by_name = traction::sim::scenario_json(traction::sim::load_scenario("paper"));
  EXPECT_EQ(by_name, traction::sim::scenario_json(traction::sim::paper_scenario()));
  EXPECT_EQ(traction::sim::scenario_json(traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/paper.json")),
            by_name);
  EXPECT_EQ(parse_scenario(R"({"duration": 30})", "d.json").plant.vehicle.mass, 6500.0);
  EXPECT_EQ(error_of(R"({"base": "tractor"})"), "bad.json: key 'base' = 'tractor' is not one of 'default', 'paper'");
  EXPECT_EQ(error_of(R"({"base": 1})"), "bad.json: key 'base' must be a string, not a number");
  EXPECT_EQ(traction::sim::builtin_scenario_names(), (std::vector<std::string>{"default", "paper"}));
}

// Every key, written and read back, over either base: the same scenario. The keys of
// every kind are changed from the base first (numbers, integers, booleans, seeds,
// choices, strings, the schedule, the field's profile and its random part).
TEST(SimScenario, FullJsonReadsBackUnchanged) {
  for (const char* base : {"default", "paper"}) {
    const std::string text = std::string(R"({"base": ")") + base + R"(", "name": "every kind", "seed": 12,
        "vehicle": {"mass": 6000}, "supervisor": {"lookup": "scan", "min_points": 12, "rho_e_slope": true},
        "estimator": {"method": "kalman"}, "family": {"method": "joint"}})";
    const auto holds_the_file = [&](const traction::sim::Scenario& sc) {
      EXPECT_EQ(sc.plant.vehicle.mass, 6000.0) << base;
      EXPECT_EQ(sc.name, "every kind") << base;
      EXPECT_EQ(sc.seed, 12u) << base;
      EXPECT_EQ(sc.supervisor.config.lookup, traction::runtime::LookupMethod::kScan) << base;
      EXPECT_EQ(sc.supervisor.config.fit.min_points, 12) << base;
      EXPECT_TRUE(sc.supervisor.rho_e_slope) << base;
      EXPECT_EQ(sc.estimator.method, traction::sim::EstimatorMethod::kKalman) << base;
      EXPECT_EQ(sc.family.method, traction::calib::Method::kJoint) << base;
    };
    const traction::sim::Scenario sc = parse_scenario(text, "x.json");
    holds_the_file(sc);
    const nlohmann::json j = traction::sim::scenario_json(sc);
    EXPECT_EQ(j["base"], base);
    const traction::sim::Scenario back = parse_scenario(j.dump(), "round.json");
    holds_the_file(back);
    EXPECT_EQ(back.base, sc.base);
    EXPECT_EQ(traction::sim::scenario_json(back), j) << base;
  }
  const traction::sim::Scenario field = parse_scenario(
      R"({"soil_schedule": [{"time": 0, "soil": "firm"}, {"time": 10, "soil": "soft", "ramp": 2.5}],
          "field": {"cone_index": [[0, 900], [30, 900], [60, 400]], "sd_kpa": 60, "correlation_length": 4, "seed": 3}})",
      "f.json");
  ASSERT_EQ(field.schedule.size(), 2u);
  EXPECT_EQ(field.schedule[1].soil, "soft");
  EXPECT_EQ(field.schedule[1].ramp, 2.5);
  EXPECT_EQ(field.field.profile.size(), 3u);
  EXPECT_EQ(field.field.profile[2].second, 400e3);
  EXPECT_EQ(field.field.sd, 60e3);
  EXPECT_EQ(field.field.seed, 3u);
  const nlohmann::json j = traction::sim::scenario_json(field);
  const traction::sim::Scenario back = parse_scenario(j.dump(), "round.json");
  EXPECT_EQ(traction::sim::scenario_json(back), j);
  // The written file holds every value itself, not only what reads back alike.
  ASSERT_EQ(back.schedule.size(), 2u);
  EXPECT_EQ(back.schedule[1].ramp, 2.5);
  EXPECT_EQ(back.schedule[1].time, 10.0);
  EXPECT_EQ(back.field.sd, 60e3);
  EXPECT_EQ(back.field.correlation_length, 4.0);
  ASSERT_EQ(back.field.samples.size(), field.field.samples.size());
  for (double x : {0.0, 17.3, 45.0, 59.9}) EXPECT_EQ(back.field.at(x), field.field.at(x)) << x;
}

// The kinds of key beyond numbers: each bad value names the file, the key path and the
// problem.
TEST(SimScenario, BadChoicesStringsSeedsScheduleAndFieldNameTheKey) {
  EXPECT_EQ(error_of(R"({"name": 3})"), "bad.json: key 'name' must be a string, not a number");
  EXPECT_EQ(error_of(R"({"seed": 1.5})"), "bad.json: key 'seed' = 1.5 must be a whole number");
  EXPECT_EQ(error_of(R"({"field": {"seed": -1}})").rfind("bad.json: key 'field.seed' = -1 is out of range", 0), 0u);
  EXPECT_EQ(error_of(R"({"family": {"source": "table"}})"),
            "bad.json: key 'family.source' = 'table' is not one of 'soils', 'generated', 'subparameters'");
  EXPECT_EQ(error_of(R"({"plant": {"traction": true}})"), "bad.json: key 'plant.traction' must be a string, not a boolean");
  EXPECT_EQ(error_of(R"({"soil_schedule": [{"time": 0, "soil": "firm", "rate": 1}]})").rfind(
                "bad.json: unknown key 'soil_schedule[0].rate'", 0),
            0u);
  EXPECT_EQ(error_of(R"({"soil_schedule": [{"time": -1, "soil": "firm"}]})").rfind(
                "bad.json: key 'soil_schedule[0].time' = -1 is out of range", 0),
            0u);
  EXPECT_EQ(error_of(R"({"soil_schedule": [{"time": 0, "soil": 7}]})"),
            "bad.json: key 'soil_schedule[0].soil' must be a string, not a number");
  EXPECT_EQ(error_of(R"({"field": {"cone_index": [[0, 800, 1]]}})"),
            "bad.json: key 'field.cone_index[0]' must be [distance m, cone index kPa]");
  EXPECT_EQ(error_of(R"({"field": {"cone_index": [[10, 800], [0, 700]]}})").rfind("bad.json: key 'field' ", 0), 0u);
  EXPECT_EQ(error_of(R"({"field": {"corelation_length": 3}})").rfind("bad.json: unknown key 'field.corelation_length'", 0),
            0u);
}

TEST(SimScenario, BadFilesNameTheFileAndTheKey) {
  EXPECT_EQ(error_of(R"({"vehicle": {"mas": 6000}})").rfind("bad.json: unknown key 'vehicle.mas' (known: cg_height, ", 0), 0u);
  EXPECT_EQ(error_of(R"({"vehicle": {"mass": "heavy"}})"), "bad.json: key 'vehicle.mass' must be a number, not a string");
  EXPECT_EQ(error_of(R"({"vehicle": {"mass": -3}})"), "bad.json: key 'vehicle.mass' = -3 is out of range: must be > 0 and <= 100000");
  EXPECT_EQ(error_of(R"({"supervisor": {"lookup": "fast"}})"),
            "bad.json: key 'supervisor.lookup' = 'fast' is not one of 'newton', 'scan'");
  EXPECT_EQ(error_of(R"({"soil_schedule": [{"time": 0, "soil": "IV"}]})"),
            "bad.json: key 'soil_schedule[0].soil' = 'IV' is not a soil defined under 'soils'");
  EXPECT_EQ(error_of(R"({"soils": {"I": {"a0": 0.7}}})").rfind("bad.json: soil 'soils.I' has kappa'(0)", 0), 0u);
  EXPECT_EQ(error_of(R"({"supervisor": {"period": 0.0015}})"),
            "bad.json: key 'supervisor.period' = 0.0015 must be a multiple of time_step = 0.001");
  EXPECT_EQ(error_of(R"({"sensors": {"speed": {"delay": true}}})"),
            "bad.json: key 'sensors.speed.delay' must be a number, not a boolean");
  EXPECT_EQ(error_of("[1, 2]"), "bad.json: the document must be an object, not an array");
  EXPECT_EQ(error_of("{\"duration\": 40,}").rfind("bad.json:1: not valid JSON: ", 0), 0u);
  EXPECT_EQ(error_of(R"({"base": "paper", "soil_schedule": [{"time": 0, "soil": "I"}, {"time": 10, "soil": "II", "ramp": 5},
                                                                {"time": 12, "soil": "III"}]})"),
            "bad.json: key 'soil_schedule[2].time' = 12 is before the previous change has ended");
}

// A phase the run never reaches, or whose ramp outlasts the run, would have no figures:
// refused when the file is read, naming the key.
TEST(SimScenario, SoilChangesAfterTheEndAreRefused) {
  EXPECT_EQ(error_of(R"({"base": "paper", "duration": 10})"),
            "bad.json: key 'soil_schedule[1].time' = 16 is not before the end of the run (duration = 10 s): soil 'II' "
            "would never be reached");
  EXPECT_EQ(error_of(R"({"base": "paper", "duration": 16})"),
            "bad.json: key 'soil_schedule[1].time' = 16 is not before the end of the run (duration = 16 s): soil 'II' "
            "would never be reached");
  EXPECT_EQ(error_of(R"({"base": "paper", "duration": 20, "soil_schedule": [{"time": 0, "soil": "I"},
                                                                             {"time": 15, "soil": "II", "ramp": 5}]})"),
            "bad.json: key 'soil_schedule[1].ramp' = 5: the change to soil 'II' ends at 20 s, not before the end of "
            "the run (duration = 20 s), so the soil never settles");
  EXPECT_NO_THROW(parse_scenario(R"({"base": "paper", "duration": 29.5})", "ok.json"));
  EXPECT_EQ(error_of(R"({"duration": 10})"),
            "bad.json: key 'soil_schedule[1].time' = 16 is not before the end of the run (duration = 10 s): soil "
            "'medium' would never be reached");
}

TEST(SimScenario, IdentificationIsSelectable) {
  const traction::sim::Scenario sc = parse_scenario(
      R"({"supervisor": {"identification": "window", "window_interval": 0.02, "replan_threshold": 0.02,
                         "outlier_threshold": 2.5, "scale_floor": 0.002, "min_points": 12}})",
      "w.json");
  const auto& c = sc.supervisor.config;
  EXPECT_EQ(c.identification, traction::runtime::Identification::kWindow);
  EXPECT_EQ(c.window_interval, 0.02);
  EXPECT_EQ(c.replan_threshold, 0.02);
  EXPECT_EQ(c.fit.outlier_threshold, 2.5);
  EXPECT_EQ(c.fit.scale_floor, 0.002);
  EXPECT_EQ(c.fit.min_points, 12);
  const nlohmann::json j = traction::sim::scenario_json(sc);
  EXPECT_EQ(traction::sim::scenario_json(parse_scenario(j.dump(), "round.json")), j);
  EXPECT_EQ(traction::sim::default_scenario().supervisor.config.identification,
            traction::runtime::Identification::kSinglePoint);
  EXPECT_EQ(error_of(R"({"supervisor": {"identification": "many"}})"),
            "bad.json: key 'supervisor.identification' = 'many' is not one of 'single_point', 'window'");
  EXPECT_EQ(error_of(R"({"supervisor": {"min_points": 17}})"),
            "bad.json: key 'supervisor.min_points' = 17 is out of range: must be >= 3 and <= 16");
  EXPECT_EQ(error_of(R"({"supervisor": {"outlier_threshold": 0.5}})").rfind(
                "bad.json: key 'supervisor.outlier_threshold' = 0.5 is out of range", 0),
            0u);
}

TEST(SimScenario, EstimatorIsSelectable) {
  const traction::sim::Scenario sc = parse_scenario(
      R"({"estimator": {"method": "kalman", "kalman": {"mu_rate": 0.2, "rho_e_rate": 0.004, "settle_time": 0.3,
                                                      "change_threshold": 0, "change_window": 0.05}}})",
      "k.json");
  EXPECT_EQ(sc.estimator.method, traction::sim::EstimatorMethod::kKalman);
  EXPECT_EQ(sc.estimator.kalman.mu_rate, 0.2);
  EXPECT_EQ(sc.estimator.kalman.rho_e_rate, 0.004);
  EXPECT_EQ(sc.estimator.kalman.settle_time, 0.3);
  EXPECT_EQ(sc.estimator.kalman.change_threshold, 0.0);
  EXPECT_EQ(sc.estimator.kalman.change_window, 0.05);
  const nlohmann::json j = traction::sim::scenario_json(sc);
  EXPECT_EQ(traction::sim::scenario_json(parse_scenario(j.dump(), "round.json")), j);
  EXPECT_EQ(traction::sim::default_scenario().estimator.method, traction::sim::EstimatorMethod::kButterworth);
  EXPECT_EQ(error_of(R"({"estimator": {"method": "lms"}})"),
            "bad.json: key 'estimator.method' = 'lms' is not one of 'butterworth', 'kalman'");
  EXPECT_EQ(error_of(R"({"estimator": {"kalman": {"mu_rat": 1}}})"),
            "bad.json: unknown key 'estimator.kalman.mu_rat' (known: change_threshold, change_window, mu_rate, "
            "rho_e_rate, settle_time)");
  EXPECT_EQ(error_of(R"({"estimator": {"kalman": {"settle_time": 0}}})").rfind(
                "bad.json: key 'estimator.kalman.settle_time' = 0 is out of range", 0),
            0u);
}

// sim/data/three_soils.csv holds the paper scenario's soils' curves, and the family of
// sim/data/scenarios/three_soil_family.json is the joint calibration of that file
// (docs/online.md): neither may go stale when the soils or the calibration change.
TEST(SimScenario, TheThreeSoilFamilyIsCalibratedFromThePaperSoils) {
  const std::string dir = std::string(TRACTION_SOURCE_DIR) + "/sim/data/";
  const traction::calib::CurveSet curves = traction::calib::read_curves_csv(dir + "three_soils.csv");
  const traction::sim::Scenario sc = traction::sim::paper_scenario();
  ASSERT_EQ(curves.curves.size(), sc.soils.size());
  for (const traction::calib::ReferenceCurve& c : curves.curves) {
    const traction::sim::Soil& soil = sc.soils.at(c.label);
    for (std::size_t i = 0; i < c.slip.size(); ++i)
      EXPECT_NEAR(c.kappa_prime[i], traction::runtime::kappa_prime(soil.q, c.slip[i]), 1e-12) << c.label;
  }
  traction::calib::CalibrationOptions opt;
  opt.method = traction::calib::Method::kJoint;
  const traction::calib::CalibrationResult r = traction::calib::calibrate(curves, opt);
  ASSERT_TRUE(r.ok) << r.refusal;
  const traction::sim::Scenario family = traction::sim::load_scenario(dir + "scenarios/three_soil_family.json");
  ASSERT_EQ(family.family.source, traction::sim::FamilySource::kSubparameters);
  for (int i = 0; i < traction::runtime::kParamCount; ++i)
    for (int k = 0; k < traction::runtime::kSubparamsPerParam; ++k)
      EXPECT_NEAR(family.family.subparameters.sub[i][k], r.calibration.sub[i][k],
                  1e-9 * (1.0 + std::fabs(r.calibration.sub[i][k])))
          << i << "," << k;
}

// The paper's rows are a reference for the paper's set-up only: the shipped variants
// (another estimator, noise, identification or family) keep it; another vehicle,
// strategy or soil does not, and says which key differs.
TEST(SimScenario, PublishedRowsAreAReferenceOnlyForThePapersSetUp) {
  using traction::sim::paper_reference_mismatch;
  const std::string dir = std::string(TRACTION_SOURCE_DIR) + "/sim/data/scenarios/";
  for (const char* file : {"kalman.json", "noise_x10.json", "window.json", "three_soil_family.json"}) {
    const traction::sim::Scenario sc = traction::sim::load_scenario(dir + file);
    for (const char* soil : {"I", "II", "III"}) EXPECT_EQ(paper_reference_mismatch(sc, soil), "") << file << " " << soil;
  }
  const traction::sim::Scenario short_run = parse_scenario(R"({"base": "paper", "duration": 30, "seed": 7})", "x.json");
  EXPECT_EQ(paper_reference_mismatch(short_run, "I"), "");
  EXPECT_EQ(paper_reference_mismatch(parse_scenario(R"({"base": "paper", "vehicle": {"mass": 7000}})", "x.json"), "II"),
            "the scenario's 'vehicle' is not the paper's");
  EXPECT_EQ(paper_reference_mismatch(parse_scenario(R"({"base": "paper", "supervisor": {"sigma": 0.5}})", "x.json"), "I"),
            "the scenario's 'supervisor.sigma' is not the paper's");
  EXPECT_EQ(paper_reference_mismatch(parse_scenario(R"({"base": "paper", "supervisor": {"enabled": false}})", "x.json"), "I"),
            "the scenario's 'supervisor.enabled' is not the paper's");
  // The default tractor is not the paper's set-up.
  EXPECT_EQ(paper_reference_mismatch(traction::sim::default_scenario(), "firm"), "the scenario's 'plant' is not the paper's");
  const traction::sim::Scenario soils = parse_scenario(
      R"({"base": "paper",
          "soils": {"I": {"published": "I", "draft_factor": 1.1}, "wet": {"a0": 0.3, "c0": 0.3, "b0": 6, "rho_e": 0.1}}})",
      "x.json");
  EXPECT_EQ(paper_reference_mismatch(soils, "I"), "soil 'I' is not the paper's soil I");
  EXPECT_EQ(paper_reference_mismatch(soils, "II"), "");
  EXPECT_EQ(paper_reference_mismatch(soils, "wet"), "soil 'wet' is not one of the paper's soils I, II, III");
}

TEST(SimScenario, ANewSoilCanBeDefinedAndScheduled) {
  const traction::sim::Scenario sc = parse_scenario(
      R"({"base": "paper", "soils": {"wet": {"a0": 0.3, "c0": 0.3, "b0": 6, "rho_e": 0.1}},
          "soil_schedule": [{"time": 0, "soil": "I"}, {"time": 10, "soil": "wet", "ramp": 2}]})",
      "x.json");
  EXPECT_EQ(sc.soils.at("wet").q.b0, 6.0);
  EXPECT_EQ(sc.schedule.back().ramp, 2.0);
}

// The paper scenario's soils are the fits of soil.hpp to the published rows: kappa within
// about 0.01 of every row, and the optimum of soil II above 20 % (see soil.hpp for why
// no concave curve through its rows has the published 18.6 %).
TEST(SimScenario, SoilsAreFittedToThePublishedRows) {
  const auto& rows = traction::sim::published_rows();
  ASSERT_EQ(rows.size(), 9u);
  const traction::sim::Scenario sc = traction::sim::paper_scenario();
  for (const char* name : {"I", "II", "III"}) {
    const traction::sim::SoilFit fit = traction::sim::fit_published_soil(rows, name, 0.04);
    EXPECT_LT(fit.kappa_rms, 0.01) << name;
    EXPECT_LT(fit.eta_rms, 0.02) << name;
    EXPECT_NEAR(sc.soils.at(name).rho_e, fit.soil.rho_e, 1e-12);
    // rho minimises the eta residuals: the derivative vanishes.
    const auto sse = [&](double rho) {
      double s = 0.0;
      for (const auto& r : rows)
        if (r.soil == name) s += std::pow(r.kappa * (1 - r.slip) / (r.kappa + rho) - r.eta_t, 2);
      return s;
    };
    EXPECT_NEAR((sse(fit.rho + 1e-5) - sse(fit.rho - 1e-5)) / 2e-5, 0.0, 1e-5) << name;
  }
  EXPECT_GT(traction::sim::fit_published_soil(rows, "II", 0.04).optimal_slip, 0.20);
}

// P_tr = kappa m g v with productivity = W v: the least-squares mass over the rows
// (without III full power, which alone implies 8.4 t) is the paper scenario's 6.4 t to 1 %.
TEST(SimScenario, MassIsTheOneThePublishedRowsImply) {
  double num = 0.0, den = 0.0;
  for (const auto& r : traction::sim::published_rows()) {
    if (r.soil == "III" && r.control == "full_power") continue;
    const double x = r.kappa * 9.80665 * r.productivity_ha_h * 1e4 / 3600.0 / 5.0;
    num += r.p_tr_kw * 1e3 * x;
    den += x * x;
  }
  EXPECT_NEAR(num / den, traction::sim::paper_scenario().plant.vehicle.mass, 0.01 * 6400.0);
}

}  // namespace
