// The reduced study matrix (the full one: ./build/bench/closed_loop_study, docs/online.md):
// the ASABE D497 plant with the paper model's table (paper_model_family.hpp) at sigma = 0.25, on two soils inside the
// family's range and one firmer than its firmest curve, judged against the plant's own
// optimum (an independent dense search, plant.hpp). The bounds are the measured figures
// with a small margin: the set-point error is the method's on a plant whose motion
// resistance grows with slip (docs/online.md explains it), not the estimator's.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "traction_source_paths.hpp"
#include "traction/runtime/generated_calibration.hpp"
#include "paper_model_family.hpp"
#include "traction/sim/closed_loop_study.hpp"
#include "traction/sim/report.hpp"
#include "traction/sim/scenario.hpp"

namespace {

using traction::sim::StudyRow;
using traction::sim::TractionModel;

StudyRow run(double cone_index, const traction::runtime::Family<double>& family = traction::testing::paper_model_family()) {
  return traction::sim::run_study_case(traction::sim::paper_scenario(), family,
                                       {TractionModel::kAsabeD497, cone_index, 0.25, "default", {}, {}});
}

const traction::runtime::Family<double>& builtin_family() {
  static const auto family = traction::runtime::Family<double>::make(traction::runtime::generated_calibration<double>());
  return family;
}

TEST(SimStudy, AsabePlantInsideThePapersModelFamilyComesWithinTwoPointsAndAQuarterPercentOfJ) {
  struct Case {
    double cone_index, error_lo, error_hi, loss_max;
  };
  // Measured: +2.05 points, J -0.27 % (300 kPa); +1.15 points, J -0.07 % (700 kPa).
  for (const Case c : {Case{300e3, 0.016, 0.022, 0.003}, Case{700e3, 0.008, 0.014, 0.001}}) {
    const StudyRow r = run(c.cone_index);
    ASSERT_TRUE(r.ran) << c.cone_index;
    ASSERT_FALSE(r.from_change_run);
    ASSERT_TRUE(r.inside);
    ASSERT_TRUE(r.ideal_setpoint.has_value());
    EXPECT_GE(r.setpoint_error(), c.error_lo) << c.cone_index;
    EXPECT_LE(r.setpoint_error(), c.error_hi) << c.cone_index;
    EXPECT_LE(r.objective_loss(), c.loss_max) << c.cone_index;
    EXPECT_GE(r.objective_loss(), 0.0);  // nothing beats the plant's optimum
    // The estimate is good: the set-point is within half a point of what a perfect
    // estimate gives with this family; the rest is the family's and the model's.
    EXPECT_NEAR(r.setpoint, *r.ideal_setpoint, 0.005) << c.cone_index;
    EXPECT_EQ(r.failed_updates, 0);
    EXPECT_FALSE(r.setpoint_at_bound);
    EXPECT_GT(r.p_tr_gain(), 0.05);  // more traction power than at 10 % slip
    EXPECT_GT(r.productivity_gain(), 0.02);
  }
  // From 1000 kPa onto 300 kPa the supervisor re-plans within the measured 0.14 s.
  const StudyRow soft = run(300e3);
  ASSERT_TRUE(soft.replan_s.has_value());
  EXPECT_LT(*soft.replan_s, 0.3);
}

// The same with the built-in table (the default's: the linear model, which follows the
// shipped curves NT + 1/B_n to 0.07 %). The bound above is no figure of the paper (it has
// no such plant): it is the paper model's table's measured error with a margin, and the
// error is the method's on this plant, planned with the paper's constant rho_e: rho_e
// grows with slip and the curves NT + 1/B_n lie below the kappa' the estimator measures,
// so a perfect estimate (ideal) already aims 2.34 / 1.57 points high (300 / 700 kPa) and
// the estimate adds +0.05 / -0.26. The paper model's table misfits the same curves (up to
// 1.4 % NRMSE) in the direction that aims 0.36 / 0.14 point lower (ideal +1.98 / +1.42);
// the runtime's search on the linear table is the dense grid's maximiser
// (RuntimeSetpoint.* on the compiled family). Planned with rho_e(s), which removes the
// bias, both tables come within a third of a point (next test but one). Measured: +2.39
// points, J -0.37 % (300 kPa); +1.30 points, J -0.09 % (700 kPa).
TEST(SimStudy, AsabePlantInsideTheDefaultLinearFamilyMissesByTheMethodsBiasNotTheEstimate) {
  ASSERT_STREQ(traction::generated::kModel, "two_exponential_linear");
  struct Case {
    double cone_index, error_lo, error_hi, loss_max, ideal, paper_ideal;
  };
  for (const Case c : {Case{300e3, 0.021, 0.027, 0.0042, 0.0234, 0.0198}, Case{700e3, 0.010, 0.016, 0.0011, 0.0157, 0.0142}}) {
    const StudyRow r = run(c.cone_index, builtin_family());
    ASSERT_TRUE(r.ran && r.inside && !r.from_change_run) << c.cone_index;
    ASSERT_TRUE(r.ideal_setpoint.has_value());
    EXPECT_GE(r.setpoint_error(), c.error_lo) << c.cone_index;
    EXPECT_LE(r.setpoint_error(), c.error_hi) << c.cone_index;
    EXPECT_LE(r.objective_loss(), c.loss_max) << c.cone_index;
    EXPECT_GE(r.objective_loss(), 0.0);
    // The estimate's share is as small as with the paper model's table; the rest is the
    // method's with this table (ideal, a perfect estimate, against the optimum).
    EXPECT_NEAR(r.setpoint, *r.ideal_setpoint, 0.005) << c.cone_index;
    EXPECT_NEAR(*r.ideal_setpoint - r.optimum.slip, c.ideal, 0.001) << c.cone_index;
    const StudyRow paper = run(c.cone_index);
    ASSERT_TRUE(paper.ideal_setpoint.has_value());
    EXPECT_NEAR(*paper.ideal_setpoint - paper.optimum.slip, c.paper_ideal, 0.001) << c.cone_index;
    EXPECT_EQ(r.failed_updates, 0);
    EXPECT_FALSE(r.setpoint_at_bound);
    EXPECT_GT(r.p_tr_gain(), 0.05);
    EXPECT_GT(r.productivity_gain(), 0.02);
  }
}

// The 6.5 t tractor with its 4-bottom plough on the ASABE plant with the family of the curves as the estimator
// measures them (kappa' = GT - GT(0), sim::model_calibration) and rho_e(s) identified from
// the operating points (supervisor.rho_e_slope): within a quarter point of the plant's
// optimum where the constant rho_e puts it 1.8-3.3 points high. Measured: +0.10 / +0.19
// points with the slope, +3.28 / +1.77 without (300 / 700 kPa).
TEST(SimStudy, IdentifiedRhoESlopeBringsTheSetpointWithinAQuarterPoint) {
  static const auto family =
      traction::runtime::Family<double>::make(traction::sim::model_calibration(TractionModel::kAsabeD497));
  traction::sim::Scenario sc = traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/tractor_6t5_4bottom.json");
  struct Case {
    double cone_index, sloped_lo, sloped_hi, constant_lo;
  };
  sc.supervisor.rho_e_slope_in_curves = false;  // GT - GT(0): the curves hold no growth
  for (const Case c : {Case{300e3, 0.0, 0.003, 0.030}, Case{700e3, 0.0, 0.0035, 0.015}}) {
    sc.supervisor.rho_e_slope = true;
    const StudyRow with = traction::sim::run_study_case(sc, family, {TractionModel::kAsabeD497, c.cone_index, 0.25, "gt", {}, {}});
    sc.supervisor.rho_e_slope = false;
    const StudyRow without = traction::sim::run_study_case(sc, family, {TractionModel::kAsabeD497, c.cone_index, 0.25, "gt", {}, {}});
    ASSERT_TRUE(with.ran && with.inside && !with.from_change_run) << c.cone_index;
    EXPECT_GE(with.setpoint_error(), c.sloped_lo) << c.cone_index;
    EXPECT_LE(with.setpoint_error(), c.sloped_hi) << c.cone_index;
    EXPECT_LE(with.objective_loss(), 1e-4) << c.cone_index;
    ASSERT_TRUE(with.ideal_setpoint.has_value());
    EXPECT_NEAR(with.setpoint, *with.ideal_setpoint, 0.001) << c.cone_index;  // the slope is well identified
    EXPECT_GE(without.setpoint_error(), c.constant_lo) << c.cone_index;
  }
}

// The 6.5 t tractor on the ASABE plant with rho_e(s) identified from the operating points,
// the curves read as net traction above its zero-slip value (rho_e_slope_in_curves, the
// default), with the built-in table (the default calibration: the linear model) and with
// the paper model's table (both of the curves NT + 1/B_n): within a point of the plant's
// optimum and J within 0.5 % of it, against the plant's own dense search. Measured
// (300 / 700 / 1000 kPa), built-in: +0.15 / +0.21 / +0.15 points, J loss 1.5e-5 / 2.4e-5 /
// 1.2e-5; with the paper's constant rho_e +2.48 / +1.50 / +1.18; with the growth counted
// again in rho_e (rho_e_slope_in_curves false) -0.48 / -0.05 / -0.04. The paper model's:
// -0.31 / +0.02 / +0.01 points, J loss 7e-5 / 0 / 0; +2.07 / +1.34 / +1.04; -0.91 / -0.21
// / -0.17. The constant rho_e misses by more with either table.
TEST(SimStudy, DefaultCalibrationWithRhoESlopeComesWithinAPointAndHalfAPercentOfJ) {
  traction::sim::Scenario sc = traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/tractor_6t5_4bottom.json");
  struct Case {
    const traction::runtime::Family<double>* family;
    double cone_index, error, constant_lo, twice;
  };
  const auto* builtin = &builtin_family();
  const auto* paper = &traction::testing::paper_model_family();
  for (const Case c : {Case{builtin, 300e3, 0.0015, 0.022, -0.0048}, Case{builtin, 700e3, 0.0021, 0.013, -0.0005},
                       Case{builtin, 1000e3, 0.0015, 0.010, -0.0004}, Case{paper, 300e3, -0.0031, 0.019, -0.0091},
                       Case{paper, 700e3, 0.0002, 0.012, -0.0021}, Case{paper, 1000e3, 0.0001, 0.009, -0.0017}}) {
    const auto& family = *c.family;
    const std::string which = fmt::format("{} at {} kPa", c.family == builtin ? "built-in" : "paper's model", c.cone_index / 1e3);
    const traction::sim::StudyCase k{TractionModel::kAsabeD497, c.cone_index, 0.25, "default", {}, {}};
    sc.supervisor.rho_e_slope = true;
    sc.supervisor.rho_e_slope_in_curves = true;
    const StudyRow r = traction::sim::run_study_case(sc, family, k);
    ASSERT_TRUE(r.ran && r.inside && !r.from_change_run) << which;
    EXPECT_NEAR(r.setpoint_error(), c.error, 0.0015) << which;
    EXPECT_LE(std::fabs(r.setpoint_error()), 0.01);
    ASSERT_TRUE(r.at_setpoint.valid);
    EXPECT_LE(r.objective_loss(), 5e-4) << which;
    EXPECT_GE(r.objective_loss(), 0.0);
    EXPECT_EQ(r.failed_updates, 0);
    EXPECT_FALSE(r.setpoint_at_bound);
    ASSERT_TRUE(r.ideal_setpoint.has_value());
    EXPECT_NEAR(r.setpoint, *r.ideal_setpoint, 0.001) << which;
    // The paper's constant rho_e misses by more; the growth counted twice as measured.
    sc.supervisor.rho_e_slope = false;
    const double constant = traction::sim::run_study_case(sc, family, k).setpoint_error();
    sc.supervisor.rho_e_slope = true;
    sc.supervisor.rho_e_slope_in_curves = false;
    const double twice = traction::sim::run_study_case(sc, family, k).setpoint_error();
    EXPECT_GE(constant, c.constant_lo) << which;
    EXPECT_NEAR(twice, c.twice, 0.0015) << which;
  }
}

// Firmer than the family's firmest curve: every look-up says UPD_CON = 0 (above_family)
// and the conventional set-point is kept (runtime/lookup.hpp), and the table says so.
TEST(SimStudy, FirmerThanTheFamilyKeepsTheConventionalSetpointAndSaysSo) {
  const StudyRow r = run(2500e3);
  EXPECT_FALSE(r.inside);
  EXPECT_GT(r.failed_updates, 5);
  EXPECT_EQ(r.failure, traction::runtime::Status::kAboveFamily);
  EXPECT_NEAR(r.setpoint, traction::sim::kConventionalSlip, 1e-12);
  EXPECT_FALSE(r.setpoint_at_bound);
  const std::string table = traction::sim::study_table({r});
  EXPECT_NE(table.find("outside the family"), std::string::npos);
  EXPECT_NE(table.find("UPD_CON = 0 (13 look-ups, above_family), set-point kept"), std::string::npos);
  // With rho_e(s) the 6.5 t tractor's 2500 kPa lies inside the table at its optimum read
  // with rho_e(0), but at 10 % slip it already runs at full power: the probe cannot move
  // the slip to measure the slope, and the conventional set-point is kept, said so.
  const auto& family = traction::testing::paper_model_family();
  traction::sim::Scenario sc = traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/tractor_6t5_4bottom.json");
  sc.supervisor.rho_e_slope = true;
  const StudyRow firm =
      traction::sim::run_study_case(sc, family, {TractionModel::kAsabeD497, 2500e3, 0.25, "default", {}, {}});
  EXPECT_FALSE(firm.inside);
  ASSERT_TRUE(firm.ideal_setpoint.has_value());
  EXPECT_EQ(firm.failure, traction::runtime::Status::kAboveFamily);
  EXPECT_FALSE(firm.replanned_after_failures);
  EXPECT_NEAR(firm.setpoint, traction::sim::kConventionalSlip, 1e-12);
  EXPECT_NE(traction::sim::study_table({firm}).find("above_family), set-point kept"), std::string::npos);
}

// The 6.5 t tractor at 1500 kPa with rho_e(s) and the default table: its 10 % point lies
// above the table with the rho_e measured there (the supervisor's first look-up fails),
// its curve read with rho_e(0) inside. The probe (supervisor.rho_e_probe_step) raises the
// set-point until the line has a slope and the curve is looked up with the line's rho_e(0):
// measured -0.07 point from the plant's optimum, J loss below 1e-4, one failed look-up
// (the supervisor's first) and then a new set-point. Without the probe the 10 % is kept.
TEST(SimStudy, FirstLookUpAboveTheFamilyIsPlannedAfterAProbeOfTheSlope) {
  const auto& family = traction::testing::paper_model_family();
  traction::sim::Scenario sc = traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/tractor_6t5_4bottom.json");
  sc.supervisor.rho_e_slope = true;
  const traction::sim::StudyCase k{TractionModel::kAsabeD497, 1500e3, 0.25, "default", {}, {}};
  const StudyRow r = traction::sim::run_study_case(sc, family, k);
  ASSERT_TRUE(r.ran && !r.from_change_run);
  EXPECT_TRUE(r.inside);
  EXPECT_NEAR(r.setpoint_error(), -0.0007, 0.0015);
  ASSERT_TRUE(r.at_setpoint.valid);
  EXPECT_LE(r.objective_loss(), 5e-4);
  EXPECT_GE(r.objective_loss(), 0.0);
  EXPECT_EQ(r.failed_updates, 1);
  EXPECT_EQ(r.failure, traction::runtime::Status::kAboveFamily);
  EXPECT_TRUE(r.replanned_after_failures);
  ASSERT_TRUE(r.ideal_setpoint.has_value());
  EXPECT_NEAR(r.setpoint, *r.ideal_setpoint, 0.002);
  EXPECT_GT(r.p_tr_gain(), 0.05);  // measured +11.5 %
  // The change from 450 kPa re-plans at once with the last soil's slope.
  ASSERT_TRUE(r.replan_s.has_value());
  EXPECT_LT(*r.replan_s, 0.3);
  EXPECT_NE(traction::sim::study_table({r}).find("above_family), then a new set-point"), std::string::npos);

  sc.supervisor.rho_e_probe_step = 0.0;
  const StudyRow kept = traction::sim::run_study_case(sc, family, k);
  EXPECT_FALSE(kept.inside);
  EXPECT_NEAR(kept.setpoint, traction::sim::kConventionalSlip, 1e-12);
  EXPECT_GT(kept.failed_updates, 5);
}

// At 200 kPa the 6.5 t tractor cannot pull the plough at 10 % slip; on the family plant at
// sigma = 0 the set-point the change run settles on (measured 18.53 %) lies below the least
// slip at which it pulls it at all: the row says the tractor stalls (no J, no gains), not a
// silent figure.
TEST(SimStudy, SetpointBelowTheLeastPullingSlipIsFlaggedAsAStall) {
  const auto& family = traction::testing::paper_model_family();
  traction::sim::Scenario sc = traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/tractor_6t5_4bottom.json");
  sc.supervisor.rho_e_slope = true;
  const StudyRow r =
      traction::sim::run_study_case(sc, family, {TractionModel::kFamily, 200e3, 0.0, "default", {}, {}});
  ASSERT_TRUE(r.ran);
  EXPECT_TRUE(r.from_change_run);
  EXPECT_NEAR(r.setpoint, 0.1853, 0.003);
  EXPECT_FALSE(r.at_setpoint.valid);
  EXPECT_FALSE(r.has_gains());
  const std::string table = traction::sim::study_table({r});
  EXPECT_NE(table.find("no steady state at the set-point (the tractor stalls)"), std::string::npos) << table;
  // The CSV's stalls column.
  const std::string csv = traction::sim::study_csv({r});
  const auto cells = [](const std::string& line) {
    std::vector<std::string> out(1);
    for (const char ch : line) {
      if (ch == ',')
        out.emplace_back();
      else
        out.back().push_back(ch);
    }
    return out;
  };
  const std::vector<std::string> head = cells(csv.substr(0, csv.find('\n')));
  const std::vector<std::string> row = cells(csv.substr(csv.find('\n') + 1, csv.size() - csv.find('\n') - 2));
  ASSERT_EQ(head.size(), row.size());
  const auto at = std::find(head.begin(), head.end(), "stalls");
  ASSERT_NE(at, head.end());
  EXPECT_EQ(row[static_cast<std::size_t>(at - head.begin())], "1");
}

// calibrate simulate on 700 kPa then 200 kPa with rho_e(s), the family plant at sigma = 0
// (the study case above, the paper model's table; the built-in linear one plans 20.37 %
// there, above the least pulling slip 19.20 %, and does not stall): the summary says the tractor
// stalls on the soft soil, with the set-point and the least slip that pulls the plough
// there (independently: steady_state's validity on either side of it), and the fixed runs
// that cannot start there have no figures instead of aborting the run.
TEST(SimStudy, SimulateSummarySaysTheTractorStalls) {
  traction::sim::Scenario sc = traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/tractor_6t5_4bottom.json");
  sc.supervisor.rho_e_slope = true;
  sc.plant.traction = TractionModel::kFamily;
  sc.supervisor.config.sigma = 0.0;
  const auto& family = traction::testing::paper_model_family();
  for (auto& [name, soil] : sc.soils) {
    const double ci = name == "soft" ? 200e3 : soil.cone_index;
    soil = traction::sim::study_soil(sc, family, {TractionModel::kFamily, ci, 0.0, "default", {}, {}}, ci);
  }
  sc.schedule = {traction::sim::SoilChange{0.0, "medium", 0.0}, traction::sim::SoilChange{12.0, "soft", 0.0}};
  sc.duration = 30.0;
  const traction::sim::Study study = traction::sim::run_study(sc, traction::testing::paper_model_calibration());
  const traction::sim::SoilReport* soft = nullptr;
  for (const traction::sim::SoilReport& rep : study.soils)
    if (rep.name == "soft") soft = &rep;
  ASSERT_NE(soft, nullptr);
  EXPECT_TRUE(soft->stalls);
  const double least = soft->least_pulling_slip;
  EXPECT_FALSE(traction::sim::steady_state(sc.plant, sc.soils.at("soft"), least - 1e-4).valid);
  EXPECT_TRUE(traction::sim::steady_state(sc.plant, sc.soils.at("soft"), least + 1e-4).valid);
  EXPECT_LT(soft->optimal.setpoint, least);
  EXPECT_FALSE(soft->conventional.missing.empty());  // 10 % cannot start on it
  const std::string text = traction::sim::summary_table(study);
  EXPECT_NE(text.find(fmt::format("soil soft: THE TRACTOR STALLS: the set-point {:.2f} % lies below {:.2f} %",
                                  100.0 * soft->optimal.setpoint, 100.0 * least)),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("soft conventional  no figures: the tractor cannot pull the implement"), std::string::npos)
      << text;
  EXPECT_EQ(traction::sim::stall_warnings(study).find("soil medium"), std::string::npos);  // medium pulls
}

// Softer than the family's softest curve (the Wismer-Luth plant at 200 kPa against the
// built-in Brixius table, the 6.5 t tractor): UPD_CON = 0 (below_family) and the
// conventional set-point kept, said in the table.
TEST(SimStudy, SofterThanTheFamilyKeepsTheConventionalSetpointAndSaysSo) {
  const auto& family = traction::testing::paper_model_family();
  traction::sim::Scenario sc = traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/tractor_6t5_4bottom.json");
  sc.supervisor.rho_e_slope = true;
  const StudyRow r =
      traction::sim::run_study_case(sc, family, {TractionModel::kWismerLuth, 200e3, 0.25, "default", {}, {}});
  ASSERT_TRUE(r.ran);
  EXPECT_FALSE(r.inside);
  EXPECT_GT(r.failed_updates, 0);
  EXPECT_EQ(r.failure, traction::runtime::Status::kBelowFamily);
  EXPECT_NEAR(r.setpoint, traction::sim::kConventionalSlip, 1e-12);
  EXPECT_FALSE(r.setpoint_at_bound);
  const std::string table = traction::sim::study_table({r});
  EXPECT_NE(table.find("outside the family"), std::string::npos);
  EXPECT_NE(table.find("below_family), set-point kept"), std::string::npos);
}

// calibrate simulate's summary says, per soil, that the look-ups failed and the set-point
// was kept, and until when: the 6.5 t tractor on 2500 kPa, firmer than the built-in table,
// then on its 700 kPa, inside it.
TEST(SimStudy, SimulateSummaryNamesFailedLookUpsAndTheKeptSetpoint) {
  traction::sim::Scenario sc = traction::sim::load_scenario(TRACTION_SOURCE_DIR "/sim/data/scenarios/tractor_6t5_4bottom.json");
  sc.soils.at("firm").cone_index = 2500e3;
  sc.schedule = {traction::sim::SoilChange{0.0, "firm", 0.0}, traction::sim::SoilChange{12.0, "medium", 0.0}};
  sc.duration = 24.0;
  sc.supervisor.rho_e_slope = false;  // the paper's constant rho_e: the look-ups alone
  const traction::sim::Study study = traction::sim::run_study(sc, traction::runtime::generated_calibration<double>());
  const std::string text = traction::sim::summary_table(study);
  EXPECT_NE(text.find("soil firm: UPD_CON = 0 on 7 look-up(s) from 0.00 s (last: above_family"), std::string::npos)
      << text;
  EXPECT_NE(text.find("the set-point was kept to the phase's end, 10.00 %"), std::string::npos);
  // On the covered soil one look-up fails while the estimate still lags the change.
  EXPECT_NE(text.find("soil medium: UPD_CON = 0 on 1 look-up(s) from 12.00 s"), std::string::npos);
  EXPECT_NE(text.find("kept until a look-up succeeded 1.00 s after the phase began"), std::string::npos);
}

}  // namespace
