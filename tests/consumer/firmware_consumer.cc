// A firmware-like program: the family compiled in from the table this build generated
// (traction_generate_params), one look-up and set-point as the supervisor would do them.
// Prints the table's input hash, so the test can tell which CSV made it, and the
// set-point; given a number (what `calibrate setpoint --calibration` answered on the
// same header), fails unless the set-point is that double exactly.
#include <traction/runtime/generated_calibration.hpp>
#include <traction/runtime/lookup.hpp>
#include <traction/runtime/setpoint.hpp>

#include <cstdio>
#include <cstdlib>

int main(int argc, char** argv) {
  namespace rt = traction::runtime;
  const auto family = rt::Family<double>::make(rt::generated_calibration<double>());
  if (!family.ok()) return 1;
  const double slip = 0.12, kappa = 0.45, rho_e = 0.05, rho_i = 0.04, sigma = 0.25;
  const auto look = rt::lookup_curve(family, {slip, kappa, rho_e});
  if (!look.upd_con()) return 2;
  const auto sp = rt::optimal_setpoint(rt::SetpointInput<double>{look.params, rho_e, rho_i, sigma, family.slip_max()});
  if (sp.status != rt::Status::kOk) return 3;
  std::printf("input_sha256 %s\ncurves %d\nindex %.17g\nsetpoint %.17g\n", traction::generated::kInputSha256,
              traction::generated::kCurveCount, look.index, sp.setpoint);
  if (argc > 1 && std::strtod(argv[1], nullptr) != sp.setpoint) {
    std::printf("differs from the expected set-point %s\n", argv[1]);
    return 4;
  }
  return 0;
}
