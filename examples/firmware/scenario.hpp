#pragma once
// A stand-in for the tractor, so that the example runs the same closed loop on a PC
// and on a bare Cortex-M4: the paper's 40 s simulation study (docs/method.md section 7) with
// three soils that are members of the compiled-in family (good, middle, bad), a slip
// controller that follows the set-point with a first-order lag, and an estimator that
// is ideal once its filters have settled. No I/O, no heap: the result is a struct.

#include <cstdint>
#include <initializer_list>

#include "controller.hpp"

namespace firmware {

struct Soil {
  float start;   // s
  float index;   // as a fraction of the family: 0 = worst curve, 1 = best
  float rho_e;
};

inline constexpr Soil kSoils[3] = {{0.0f, 0.9f, 0.04f}, {16.0f, 0.5f, 0.07f}, {29.0f, 0.1f, 0.09f}};
inline constexpr float kDuration = 40.0f;            // s
inline constexpr float kPeriod = 0.01f;              // s, 100 Hz control task
inline constexpr float kSlipLag = 0.3f;              // s, slip controller time constant
inline constexpr float kEstimatorSettling = 0.5f;    // s, estimate flagged invalid before
inline constexpr float kDropoutStart = 20.0f;        // s, a sensor drop-out: the estimate
inline constexpr float kDropoutEnd = 20.5f;          //    is flagged invalid in between

// A step that attempted an update (kUpdated or kUpdateFailed), for comparing runs.
struct UpdateRecord {
  int step;
  rt::Event event;
  rt::Status status;
  float setpoint;
  float index;
};
inline constexpr int kMaxRecords = 16;

struct ScenarioResult {
  rt::Status boot;
  float final_setpoint[3];  // set-point at the end of each soil
  float final_index[3];     // curve index the supervisor believes in then
  int updates;
  int failed_updates;
  int rejected_steps;
  int steps;
  // FNV-1a over every step's (phase, event, status): equal digests mean the two runs
  // went through the same decisions at the same steps.
  std::uint32_t decisions;
  int records;  // the first kMaxRecords update attempts
  UpdateRecord record[kMaxRecords];
};

inline std::uint32_t fnv1a(std::uint32_t h, std::uint32_t byte) noexcept {
  return (h ^ byte) * 16777619u;
}

// A family with both exponentials, for the cost and accuracy of the generic path (a
// calibration whose second exponential is active: Family<T> with every term): the
// compiled-in one with c1 exp(-b1 s), c1 = 0.03, b1 = 1.2 added to every curve. It
// leaves df/dk as it is (the row of c1 is constant), so the family stays ordered, and
// lowers kappa'(0) by 0.03, so that Remark 2's s0 > 0 when rho_i < 0.03 + a0 - c0.
template <typename T>
constexpr rt::Calibration<T> with_second_exponential(rt::Calibration<T> cal) noexcept {
  cal.sub[rt::kC1][0] = T(0.03);
  cal.sub[rt::kB1][0] = T(1.2);
  return cal;
}

inline float soil_index(const rt::GeneratedFamily<float>& f, const Soil& s) noexcept {
  return 1.0f + s.index * static_cast<float>(f.size() - 1);
}

// `step` is the control task, controller_step by default; the target's cost image
// passes one that also counts its instructions and stack.
template <typename Step = decltype(&controller_step)>
ScenarioResult run_scenario(Controller& c, Step step = &controller_step) noexcept {
  ScenarioResult r{};
  r.decisions = 2166136261u;
  r.boot = controller_boot(c, 0.25f, 0.04f);
  float slip = c.state.setpoint;
  const int steps = static_cast<int>(kDuration / kPeriod + 0.5f);
  for (int i = 1; i <= steps; ++i) {
    const float t = static_cast<float>(i) * kPeriod;
    const int soil = t < kSoils[1].start ? 0 : t < kSoils[2].start ? 1 : 2;
    const Soil& s = kSoils[soil];
    const float k = soil_index(c.family, s);
    const bool valid = t >= kEstimatorSettling && !(t > kDropoutStart && t <= kDropoutEnd);
    const rt::Measurement<float> m{slip, c.family.kappa_prime(k, slip) - s.rho_e, s.rho_e,
                                   valid ? rt::Status::kOk : rt::Status::kNoEstimate};
    const rt::SupervisorOutput<float> out = step(c, kPeriod, m);
    r.updates += out.event == rt::Event::kUpdated;
    r.failed_updates += out.event == rt::Event::kUpdateFailed;
    r.rejected_steps += out.event == rt::Event::kRejected;
    r.steps = i;
    for (const auto byte : {static_cast<std::uint32_t>(out.phase), static_cast<std::uint32_t>(out.event),
                            static_cast<std::uint32_t>(out.status)})
      r.decisions = fnv1a(r.decisions, byte);
    if ((out.event == rt::Event::kUpdated || out.event == rt::Event::kUpdateFailed) &&
        r.records < kMaxRecords)
      r.record[r.records++] = UpdateRecord{i, out.event, out.status, out.setpoint, c.state.index};
    slip += (out.setpoint - slip) * (kPeriod / kSlipLag);
    r.final_setpoint[soil] = out.setpoint;
    r.final_index[soil] = c.state.index;
  }
  return r;
}

}  // namespace firmware
