#include "traction/calib/pipeline.hpp"
#include "fit_warnings.hpp"
#include "pipeline_internal.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <limits>
#include <string>

#include "traction/runtime/family.hpp"

namespace traction::calib {

using namespace detail;

const char* to_string(Method m) noexcept { return m == Method::kJoint ? "joint" : "paper"; }

namespace {

// The joint method's choice: the valid family of least cost; the paper's when it follows
// the points better than every joint one (the joint fits start from it, so that is rare).
// Where no joint family is valid, the reason of the least costly refused attempt.
CandidateFamily choose_joint_or_paper(const CurveSet& set, CalibrationResult& r, const CalibrationOptions& options,
                                      const fit::FamilyConditions& conditions, const CandidateFamily& paper,
                                      std::string& joint_failure) {
  CandidateFamily chosen = paper;
  CandidateFamily joint = joint_family(set, r, options, conditions, paper);
  if (joint.valid && (!paper.valid || joint.cost <= paper.cost)) {
    chosen = joint;
    r.joint = joint.joint;
  } else if (paper.valid) {
    r.warnings.push_back(joint.valid ? "the three stages' family follows the points better than every joint family; it is used"
                                     : "no joint family met every condition; the three stages' family is used instead "
                                       "(see the report's attempts)");
    r.method_used = Method::kPaper;
  }
  if (!joint.valid) {
    const MethodAttempt* least = nullptr;
    for (const MethodAttempt& a : r.attempts)
      if (a.method.rfind("joint", 0) == 0 && !a.valid && (least == nullptr || a.cost < least->cost)) least = &a;
    joint_failure = least == nullptr ? std::string("it made no attempt")
                                     : fmt::format("{}: {}", least->method, least->detail);
  }
  return chosen;
}

}  // namespace

CalibrationResult calibrate(const CurveSet& set, const CalibrationOptions& options) {
  if (options.n_curves < 3 || options.n_curves > runtime::kMaxCurves)
    throw std::invalid_argument("calibrate: n_curves must be in [3, kMaxCurves]");
  if (!(options.s1 > 0.0 && options.s1 < 1.0)) throw std::invalid_argument("calibrate: s1 must be in (0, 1)");
  CalibrationResult r;
  r.input_file = set.file;
  r.input_sha256 = set.sha256;
  r.input_name = std::filesystem::path(set.file).filename().string();
  r.options = options;
  r.method_used = options.method;
  const auto done = [&](const char* phase) {
    if (options.phase_done) options.phase_done(phase);
  };
  try {
    fit_stage1(set, options, r);
    done("stage 1");
    check_data(set, options, r);
    done("data checks");
    choose_stage2_x(options, r);
  } catch (const Refusal& e) {
    r.refusal = e.what();
    r.refused_curves = e.curves;
    r.refused_at_slips = e.slips;
    return r;
  }
  regress(r, options);
  clean_constant_parameters(r);
  r.paper_calibration = r.calibration;
  r.conditions = conditions_for(r, options);
  const fit::FamilyConditions& conditions = r.conditions;
  done("stages 2 and 3");
  const CandidateFamily paper = paper_family(set, r, options, conditions);
  done("paper family");
  CandidateFamily chosen = paper;
  std::string joint_failure;  // why the joint method found no family, where it found none
  if (options.method == Method::kJoint) {
    chosen = choose_joint_or_paper(set, r, options, conditions, paper, joint_failure);
    done("joint family");
  }
  finish_family(set, r, chosen);
  detail::add_fit_warnings(r);
  if (chosen.valid) {
    const std::string poor = worst_followed(set, r, options, chosen, kFollowWarnMargin);
    if (!poor.empty()) r.warnings.push_back("the family follows " + poor);
  }
  done("family checks");
  r.subparameter_covariance = subparameter_covariance(set, r, conditions, chosen);
  detail::add_covariance_warnings(r);
  done("family covariance");
  r.ok = chosen.valid;
  if (!r.ok) {
    r.refusal = fmt::format("{}: no family met every condition; the best one, {}, fails: {}{}", set.file,
                            chosen.method, chosen.failure,
                            options.method == Method::kPaper
                                ? chosen.failure.find("--method joint") == std::string::npos
                                      ? " (--method joint fits the family to the points under the same conditions)"
                                      : ""
                                : "; the joint method's best attempt, " + joint_failure);
  }
  if (options.progress) {
    options.progress(fmt::format("family: {} ({} attempts)", r.ok ? chosen.method : "none valid", r.attempts.size()));
  }
  return r;
}

}  // namespace traction::calib
