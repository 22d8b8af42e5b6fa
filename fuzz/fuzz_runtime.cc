// The runtime on arbitrary doubles: look-up (both methods), set-point (both searches)
// and a run of supervisor steps, on the compiled-in family and on a family whose
// subparameters come from the input. Invariants beyond the sanitizers:
//   - a look-up with UPD_CON = 1 has a finite index in [1, n];
//   - a set-point with status kOk is finite and in [s0, s1];
//   - the supervisor's set-point is always finite: a new one in [0, s1] when it
//     updated, the previous one otherwise.

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <initializer_list>

#include "traction/runtime/generated_calibration.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/runtime/supervisor.hpp"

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
  for (rt::LookupMethod m : {rt::LookupMethod::kNewton, rt::LookupMethod::kScan}) {
    const auto look = rt::lookup_curve(family, op, m);
    if (!look.upd_con()) continue;
    require(std::isfinite(look.index) && look.index >= T(1) && look.index <= T(family.size()));
    for (rt::SearchMethod sm : {rt::SearchMethod::kNewton, rt::SearchMethod::kGoldenSection}) {
      rt::SetpointOptions<T> opt;
      opt.method = sm;
      const auto r = rt::optimal_setpoint<T>({look.params, op.rho_e, rho_i, sigma, s1}, opt);
      if (r.status != rt::Status::kOk) continue;
      require(std::isfinite(r.setpoint) && r.setpoint >= r.s0 && r.setpoint <= s1);
    }
  }
  rt::SupervisorConfig<T> config;
  config.sigma = sigma;
  config.rho_i = rho_i;
  rt::SupervisorState<T> state = rt::supervisor_start(config);
  for (int step = 0; step < 8 && in.left >= 4 * sizeof(double); ++step) {
    const T dt = static_cast<T>(in.next());
    const rt::Measurement<T> m{static_cast<T>(in.next()), static_cast<T>(in.next()),
                               static_cast<T>(in.next()), (step & 1) == 0};
    const T previous = state.setpoint;
    const auto out = rt::supervisor_step(family, config, state, dt, m);
    require(std::isfinite(out.setpoint));
    if (out.event == rt::Event::kUpdated) {
      require(out.status == rt::Status::kOk && out.setpoint >= T(0) && out.setpoint <= s1);
    } else {
      require(out.setpoint == previous);  // nothing valid known: the previous set-point stays
    }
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
