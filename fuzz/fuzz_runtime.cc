// The runtime on arbitrary doubles: look-up (both methods), set-point (both searches)
// and a run of supervisor steps, on the compiled-in family and on a family whose
// subparameters come from the input. Invariants beyond the sanitizers:
//   - a look-up with UPD_CON = 1 has a finite index in [1, n];
//   - a set-point with status kOk has every figure finite and the set-point in [s0, s1],
//     on look-ups and on curves taken from the input directly (denormal a0 or rho_i
//     among them), and maximises J against a grid (tests/invariants/setpoint_checks.hpp);
//   - a look-up with UPD_CON = 1 has finite q and kappa';
//   - the supervisor's set-point is always finite: a new one in [0, s1] when it
//     updated, the previous one otherwise; with the single-point look-up and with the
//     window fit (Identification::kWindow);
//   - a window fit with status kOk has a finite index in [1, n], rho_e in [0, kMaxRho],
//     at least min_points points used and finite, non-negative errors.

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <initializer_list>

#include "traction/runtime/generated_calibration.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/runtime/supervisor.hpp"
#include "traction/runtime/window_fit.hpp"
#include "../tests/invariants/setpoint_checks.hpp"

namespace {

namespace rt = traction::runtime;

struct Reader {
  const std::uint8_t* p;
  std::size_t left;
  double next() {
    double v = 0.0;
    if (left >= sizeof v) {
      std::memcpy(&v, p, sizeof v);
      p += sizeof v;
      left -= sizeof v;
    }
    return v;
  }
};

void require(bool ok) {
  if (!ok) std::abort();
}

template <typename T>
void exercise(const rt::Family<T>& family, Reader& in) {
  const T s1 = family.slip_max();
  const rt::OperatingPoint<T> op{static_cast<T>(in.next()), static_cast<T>(in.next()), static_cast<T>(in.next())};
  const T rho_i = static_cast<T>(in.next());
  const T sigma = static_cast<T>(in.next());
  for (rt::LookupMethod m : {rt::LookupMethod::kHalley, rt::LookupMethod::kScan}) {
    const auto look = rt::lookup_curve(family, op, m);
    if (!look.upd_con()) continue;
    require(std::isfinite(look.index) && look.index >= T(1) && look.index <= T(family.size()));
    const rt::CurveParams<T>& q = look.params;
    require(std::isfinite(look.kappa_prime) && std::isfinite(q.a0) && std::isfinite(q.c0) && std::isfinite(q.b0) &&
            std::isfinite(q.c1) && std::isfinite(q.b1) && std::isfinite(q.d));
    for (rt::SearchMethod sm : {rt::SearchMethod::kHalley, rt::SearchMethod::kGoldenSection}) {
      rt::SetpointOptions<T> opt;
      opt.method = sm;
      const rt::SetpointInput<T> sp_in{look.params, op.rho_e, rho_i, sigma, s1};
      const auto r = rt::optimal_setpoint<T>(sp_in, opt);
      // A one-exponential curve also through the search GeneratedFamily uses: the same
      // status, and a set-point in range.
      if (rt::fits_terms<0u>(look.params)) {
        const auto r0 = rt::optimal_setpoint<T, 0u>(sp_in, opt);
        require(r0.status == r.status);
        require(traction::checks::setpoint_ok(r0, s1, 0, "one-exponential"));
      }
      require(traction::checks::setpoint_ok(r, s1, 0, "look-up's"));
      if (r.status == rt::Status::kOk) require(traction::checks::maximises(sp_in, r, opt.tolerance, 0, "look-up's"));
    }
  }
  // A curve from the input as it is: any q, rho_e, rho_i.
  {
    const rt::CurveParams<T> q{static_cast<T>(in.next()), static_cast<T>(in.next()), static_cast<T>(in.next()),
                               static_cast<T>(in.next()), static_cast<T>(in.next()), static_cast<T>(in.next())};
    const rt::SetpointInput<T> sp_in{q, op.rho_e, rho_i, sigma, s1};
    const rt::SetpointOptions<T> opt;
    const auto r = rt::optimal_setpoint<T>(sp_in, opt);
    require(traction::checks::setpoint_ok(r, s1, 0, "drawn"));
    if (r.status == rt::Status::kOk) require(traction::checks::maximises(sp_in, r, opt.tolerance, 0, "drawn"));
  }

  constexpr int kWindow = 8;
  rt::PointWindow<T, kWindow> window;
  for (int j = 0; j < kWindow && in.left >= 3 * sizeof(double); ++j)
    window.push({static_cast<T>(in.next()), static_cast<T>(in.next()), static_cast<T>(in.next())});
  rt::WindowFitOptions<T> fit_options;
  fit_options.min_points = rt::kMinWindowPoints;
  const auto fit = rt::fit_window(family, window, fit_options);
  if (fit.ok()) {
    require(std::isfinite(fit.index) && fit.index >= T(1) && fit.index <= T(family.size()));
    require(fit.rho_e >= T(0) && fit.rho_e <= T(rt::kMaxRho) && fit.used >= fit_options.min_points);
    require(std::isfinite(fit.rms) && fit.rms >= T(0) && std::isfinite(fit.kappa_error) && fit.kappa_error >= T(0));
  }

  rt::SupervisorConfig<T> config;
  config.sigma = sigma;
  config.rho_i = rho_i;
  rt::SupervisorState<T> state = rt::supervisor_start(config);
  rt::SupervisorConfig<T> window_config = config;
  window_config.identification = rt::Identification::kWindow;
  window_config.fit = fit_options;
  window_config.collection_time = T(0);
  rt::SupervisorState<T, kWindow> window_state = rt::supervisor_start<kWindow>(window_config);
  const auto step_checked = [&](const rt::SupervisorConfig<T>& c, auto& st, T dt, const rt::Measurement<T>& m) {
    const T previous = st.setpoint;
    const auto out = rt::supervisor_step(family, c, st, dt, m);
    require(std::isfinite(out.setpoint));
    if (out.event == rt::Event::kUpdated) {
      require(out.status == rt::Status::kOk && out.setpoint >= T(0) && out.setpoint <= s1);
    } else {
      require(out.setpoint == previous);  // nothing valid known: the previous set-point stays
    }
  };
  for (int step = 0; step < 16 && in.left >= 4 * sizeof(double); ++step) {
    const T dt = static_cast<T>(in.next());
    const rt::Measurement<T> m{static_cast<T>(in.next()), static_cast<T>(in.next()),
                               static_cast<T>(in.next()),
                               (step & 3) != 3 ? rt::Status::kOk : rt::Status::kNoEstimate};
    step_checked(config, state, dt, m);
    step_checked(window_config, window_state, dt, m);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in{data, size};
  static const auto compiled = rt::Family<double>::make(rt::generated_calibration<double>());
  if (size > 0 && (data[0] & 1)) {
    Reader copy = in;
    exercise(compiled, copy);
    static const auto compiled_f = rt::Family<float>::make(rt::generated_calibration<float>());
    exercise(compiled_f, in);
    return 0;
  }
  rt::Calibration<double> cal = rt::generated_calibration<double>();
  for (int i = 0; i < rt::kParamCount; ++i)
    for (int j = 0; j < rt::kSubparamsPerParam; ++j) cal.sub[i][j] = in.next();
  cal.n = 2 + static_cast<int>(static_cast<unsigned>(size) % 300);
  cal.s1 = in.next();
  const auto family = rt::Family<double>::make(cal);
  exercise(family, in);
  return 0;
}
