#pragma once
// The family of the paper's model on the shipped curves (`calibrate --curves
// data/soils.csv --model two_exponential`, joint): the closed-loop figures the sim tests
// assert were measured with it. The built-in table is the default's choice, --model
// auto's (the linear model on these curves).

#include <string>

#include "traction_source_paths.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/runtime/family.hpp"

namespace traction::testing {

inline const runtime::Calibration<double>& paper_model_calibration() {
  static const runtime::Calibration<double> calibration =
      calib::calibrate(calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv")).calibration;
  return calibration;
}

inline const runtime::Family<double>& paper_model_family() {
  static const runtime::Family<double> family = runtime::Family<double>::make(paper_model_calibration());
  return family;
}

}  // namespace traction::testing
