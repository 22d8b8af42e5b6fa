// Soils that change along the field (field.hpp): the profile's steps and ramps, the
// random part's moments and correlation against the closed forms of its process, and a
// closed-loop run over a step in cone index judged per stretch against the plant's own
// optimum.

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "traction_source_paths.hpp"
#include "traction/io/errors.hpp"
#include "traction/runtime/generated_calibration.hpp"
#include "paper_model_family.hpp"
#include "traction/sim/closed_loop_study.hpp"
#include "traction/sim/field.hpp"
#include "traction/sim/scenario.hpp"
#include "traction/sim/simulation.hpp"

namespace {

using traction::sim::ConeIndexField;
using traction::sim::make_field;

TEST(SimField, ProfileIsPiecewiseLinearWithSteps) {
  const ConeIndexField f = make_field({{0, 900e3}, {60, 900e3}, {60, 400e3}, {80, 400e3}, {100, 800e3}}, 0.0, 0.0, 1, 200);
  EXPECT_EQ(f.at(-5.0), 900e3);
  EXPECT_EQ(f.at(30.0), 900e3);
  EXPECT_EQ(f.at(59.999), 900e3);
  EXPECT_EQ(f.at(60.0), 400e3);  // the step takes the later value from its distance on
  EXPECT_NEAR(f.at(90.0), 600e3, 1e-6);
  EXPECT_EQ(f.at(500.0), 800e3);
  EXPECT_THROW(make_field({{10, 900e3}, {5, 400e3}}, 0.0, 0.0, 1, 100), std::invalid_argument);
  EXPECT_THROW(make_field({{0, 900e3}}, 50e3, 0.0, 1, 100), std::invalid_argument);
}

// Z is Ornstein-Uhlenbeck in distance: mean 0, variance sd^2, correlation exp(-dx / l).
TEST(SimField, RandomPartHasItsSdAndCorrelationLength) {
  const double sd = 100e3, ell = 5.0, length = 50000.0, mean = 1e6;
  const ConeIndexField f = make_field({{0, mean}}, sd, ell, 7, length);
  const double h = 0.5;
  const int n = static_cast<int>(length / h);
  const int lag = static_cast<int>(ell / h);
  std::vector<double> z(static_cast<std::size_t>(n));
  double m = 0.0;
  for (int i = 0; i < n; ++i) m += (z[static_cast<std::size_t>(i)] = f.at(i * h) - mean) / n;
  double var = 0.0, cov = 0.0;
  for (int i = 0; i < n; ++i) var += (z[i] - m) * (z[i] - m) / n;
  for (int i = 0; i + lag < n; ++i) cov += (z[i] - m) * (z[i + lag] - m) / (n - lag);
  // 5000 correlation lengths: standard errors about 1.4 % of sd for the mean, 2 % for sd.
  EXPECT_NEAR(m, 0.0, 0.05 * sd);
  EXPECT_NEAR(std::sqrt(var), sd, 0.05 * sd);
  EXPECT_NEAR(cov / var, std::exp(-1.0), 0.03);
  // Deterministic from its seed.
  EXPECT_EQ(make_field({{0, mean}}, sd, ell, 7, 100).at(37.3), make_field({{0, mean}}, sd, ell, 7, 100).at(37.3));
  EXPECT_NE(make_field({{0, mean}}, sd, ell, 8, 100).at(37.3), f.at(37.3));
}

const char* kStepField = R"({
  "base": "paper",
  "duration": 40.0,
  "plant": {"traction": "asabe_d497"},
  "soil_schedule": [{"time": 0.0, "soil": "I", "ramp": 0.0}],
  "family": {"source": "generated"},
  "field": {"cone_index": [[0, 1000], [45, 1000], [45, 350]]}
})";

TEST(SimField, ScenarioKeyReadsBackUnchanged) {
  const traction::sim::Scenario sc = traction::sim::parse_scenario(kStepField, "step_field.json");
  EXPECT_EQ(sc.field.at(10.0), 1000e3);
  EXPECT_EQ(sc.field.at(50.0), 350e3);
  const traction::sim::Scenario back = traction::sim::parse_scenario(traction::sim::scenario_json(sc).dump(), "back.json");
  EXPECT_EQ(traction::sim::scenario_json(back), traction::sim::scenario_json(sc));
}

// The 6.5 t tractor with its 4-bottom plough drives from firm (1000 kPa) onto soft soil (350 kPa)
// at 45 m: on each stretch the set-point comes within the measured distance of the
// plant's optimum for that soil.
TEST(SimField, AStepInConeIndexAlongTheFieldIsFollowedStretchByStretch) {
  traction::sim::Scenario sc = traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/tractor_6t5_4bottom.json");
  sc.schedule = {{0.0, "firm", 0.0}};
  sc.duration = 40.0;
  sc.field = make_field({{0, 1000e3}, {45, 1000e3}, {45, 350e3}}, 0.0, 0.0, 1, 1000.0);
  const auto& family = traction::testing::paper_model_family();
  const traction::sim::RunResult run = traction::sim::run_scenario(sc, family);
  const std::vector<traction::sim::StretchResult> st = traction::sim::field_stretches(sc, run);
  ASSERT_EQ(st.size(), 2u);
  // Measured, planning with the measured rho_e(s) (the scenario's supervisor.rho_e_slope):
  // firm, set-point 15.23 % against an optimum of 15.23 % (the slip held near 11 % by the
  // drive train's power); soft, 17.34 % against 17.05 %, the change at 14.8 s.
  ASSERT_TRUE(sc.supervisor.rho_e_slope);
  ASSERT_TRUE(st[0].settled && st[1].settled);
  ASSERT_TRUE(st[0].optimum.valid && st[1].optimum.valid);
  EXPECT_NEAR(st[0].setpoint - st[0].optimum.slip, 0.0, 0.002) << st[0].setpoint;
  EXPECT_NEAR(st[1].setpoint - st[1].optimum.slip, 0.0030, 0.002) << st[1].setpoint;
  EXPECT_GT(std::fabs(st[1].setpoint - st[0].setpoint), 0.005);  // the supervisor re-planned on the soft stretch
  EXPECT_GT(st[1].optimum.slip, st[0].optimum.slip + 0.015);
  EXPECT_GT(st[1].slip, st[0].slip + 0.03);  // the soft stretch slips more: the field reached the plant
  EXPECT_NEAR(st[1].enter, 14.8, 1.0);
}

TEST(SimField, ARandomPartNeedsAProfile) {
  try {
    traction::sim::parse_scenario(R"({"plant": {"traction": "asabe_d497"}, "field": {"sd_kpa": 80, "correlation_length": 5}})",
                                  "no_profile.json");
    FAIL() << "accepted a random field without a profile";
  } catch (const traction::io::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no_profile.json: key 'field.sd_kpa' needs the profile"), std::string::npos)
        << e.what();
  }
}

TEST(SimField, NeedsATyreSoilPlant) {
  try {
    traction::sim::parse_scenario(R"({"base": "paper", "field": {"cone_index": [[0, 800]]}})", "family_field.json");
    FAIL() << "accepted a field on the family plant";
  } catch (const traction::io::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("family_field.json: key 'field' needs a plant on the cone index"), std::string::npos)
        << e.what();
  }
}

}  // namespace
