#pragma once
// The closed loop against tyre-soil plants it does not share (docs/online.md, "The
// closed loop on an honest plant"): one run per case of plant model x cone index x
// sigma x calibration, each judged against the plant's own optimum (plant.hpp).
//
// One run. The scenario's vehicle, sensors (noise on), estimator and supervisor; the
// plant's traction model set to the case's, the supervisor's sigma to the case's, and
// the soil schedule
//
//   0 s            a soil of cone index kStartConeIndex (firm if the case is soft, and
//                  the other way round), so that the case's soil is a change,
//   kChangeTime    the case's soil (a step), until kChangeTime + kSettleTime,
//
// with the given family. Measured on the case's soil: the set-point and the true vehicle
// slip settled (the scenario's settle_window at the end), the time from the change to the
// first new set-point (the re-plan time), the updates that failed (UPD_CON = 0), and, in
// closed form on the plant (steady_state at a common slip), J, P_tr and productivity at
// the plant's optimum, at the slip reached, and at the conventional 10 % slip.
//
// Which soils the family covers: a case is "inside" when the family's look-up brackets
// the plant's operating point at its optimum as the estimator would see it (true kappa,
// rho_e as measured by eq. 14); outside, the supervisor keeps its set-point (UPD_CON = 0,
// runtime/lookup.hpp) and the row says so.
//
// Example:
//   traction::sim::Scenario base = traction::sim::default_scenario();
//   auto family = traction::runtime::Family<double>::make(cal);
//   traction::sim::StudyRow row = traction::sim::run_study_case(base, family,
//       {traction::sim::TractionModel::kAsabeD497, 800e3, 0.25, "default"});

#include <optional>
#include <string>
#include <vector>

#include "traction/runtime/family.hpp"
#include "traction/sim/plant.hpp"
#include "traction/sim/scenario.hpp"

namespace traction::sim {

inline constexpr double kChangeTime = 12.0;  // s
inline constexpr double kSettleTime = 18.0;  // s on the case's soil
inline constexpr double kSoftFirmSplit = 800e3;  // Pa: cases below start on firm soil, others on soft
inline constexpr double kStartSoft = 400e3, kStartFirm = 1600e3;  // Pa
inline constexpr double kConventionalSlip = 0.10;

struct StudyCase {
  TractionModel plant = TractionModel::kAsabeD497;
  double cone_index = 0.0;  // Pa
  double sigma = 0.25;
  std::string calibration;  // a label for the family
};

// Closed-form figures at one slip (steady_state), with J for the case's sigma.
struct StudyPoint {
  double slip = 0.0;
  double objective = 0.0;
  double p_tr_kw = 0.0;
  double productivity_ha_h = 0.0;
  bool valid = false;
};

struct StudyRow {
  StudyCase c;
  bool inside = false;             // the family brackets the plant's optimum (see above)
  double setpoint = 0.0;           // settled, on the case's soil
  double slip = 0.0;               // settled true vehicle slip
  std::optional<double> replan_s;  // change to the first new set-point
  int failed_updates = 0;          // UPD_CON = 0 on the case's soil
  bool setpoint_at_bound = false;  // the set-point is s1 or the supervisor's lower limit
  bool optimum_at_power_limit = false;
  StudyPoint optimum, reached, conventional;
  double setpoint_error() const noexcept { return setpoint - optimum.slip; }
  // 1 - J(reached) / J(optimum), and the gains of the slip reached over 10 % slip.
  double objective_loss() const noexcept { return 1.0 - reached.objective / optimum.objective; }
  double p_tr_gain() const noexcept { return reached.p_tr_kw / conventional.p_tr_kw - 1.0; }
  double productivity_gain() const noexcept {
    return reached.productivity_ha_h / conventional.productivity_ha_h - 1.0;
  }
};

// A family from curves of another model than the built-in table's Brixius ones: the
// project's calibration (calib::calibrate, default options) of the Wismer-Luth curves
// kappa'(s) = NT(s) - NT(0) = 0.75 (1 - exp(-0.3 C_n s)) for kWismerLuthNumerics, 50
// points each on [0, s1]. Throws calib::CalibrationError if the calibration fails.
inline constexpr double kWismerLuthNumerics[] = {4, 6, 8, 11, 15, 20, 30};
runtime::Calibration<double> wismer_luth_calibration();

StudyRow run_study_case(const Scenario& base, const runtime::Family<double>& family, const StudyCase& c);

// The table of a study, one line per row (docs/online.md shows it).
std::string study_table(const std::vector<StudyRow>& rows);
// Header and rows as CSV, for the figure.
std::string study_csv(const std::vector<StudyRow>& rows);

}  // namespace traction::sim
