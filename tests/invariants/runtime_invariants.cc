// The runtime's output invariants under 10^7 random inputs (NaN, +-inf, denormals, huge
// values, and plausible ones), on the compiled-in family in double and float, and on a
// family of the linear model (runtime_test_families.hpp linear_family):
//   - a look-up either has UPD_CON = 1 with a finite index in [1, n] and finite q and
//     kappa', or a status;
//   - a set-point with status kOk has every figure finite (set-point, s0, kappa, eta_t,
//     J) and the set-point in [s0, s1], s0 >= 0; on look-ups of either family and on
//     curves drawn directly (a0, rho_i and the rest special now and then: a denormal
//     a0 or rho_i must not give kOk with eta_t = -inf; a bias-free curve without
//     rolling resistance, D(0) = 0, must not give kOk with eta_t = 0 / 0);
//   - that set-point maximises J: J there is at least the largest J on a grid of 65
//     slips over [s0, s1] (less a rounding allowance), for every set-point of the
//     linear family (whose soils include some with kappa < 0 at every slip, where J is
//     not unimodal) and every 16th of the others;
//   - every supervisor step gives a finite set-point: a new one in [0, s1] when it
//     updated, the previous one (with the reason) otherwise; for the paper's single-point
//     supervisor and for one with a 16-point window (Identification::kWindow);
//   - a window fit with status kOk has a finite index in [1, n], rho_e in [0, kMaxRho],
//     at least min_points points used and finite, non-negative errors (one fit every
//     64 inputs, on the 16 most recent random points, or the 16 most recent valid ones);
//   - the Kalman estimator (kalman.hpp), fed a random sensor sample every 4 inputs
//     (each channel within 10 % of a tractor's value, now and then one special value):
//     either a status with all numbers 0, or finite slip in [-1, 1], kappa, rho_e, mu
//     and non-negative variances.
// Prints the counts and "N passed, 0 failed"; exits non-zero on the first violation.
//
// Run: ./build/tests/runtime_invariants [COUNT]

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>

#include "traction/runtime/generated_calibration.hpp"
#include "traction/runtime/kalman.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/runtime/supervisor.hpp"
#include "traction/runtime/window_fit.hpp"
#include "../test_size.hpp"
#include "../unit/runtime_test_families.hpp"
#include "setpoint_checks.hpp"

namespace {

namespace rt = traction::runtime;
namespace chk = traction::checks;

// Mostly plausible values, often special ones: the runtime must tell them apart.
template <typename T>
T draw(std::mt19937_64& rng, T lo, T hi) {
  const std::uint64_t pick = rng() % 16;
  switch (pick) {
    case 0: return std::numeric_limits<T>::quiet_NaN();
    case 1: return std::numeric_limits<T>::infinity();
    case 2: return -std::numeric_limits<T>::infinity();
    case 3: return std::numeric_limits<T>::denorm_min() * static_cast<T>(rng() % 1000);
    case 4: return static_cast<T>((rng() & 1) ? 1e30 : -1e30);
    case 5: {  // any bit pattern
      T v;
      std::uint64_t b = rng();
      std::memcpy(&v, &b, sizeof v);
      return v;
    }
    case 6: return T(0);
    default: return lo + (hi - lo) * static_cast<T>(std::uniform_real_distribution<double>(0, 1)(rng));
  }
}

struct Counts {
  long lookups = 0, upd_con = 0, setpoints = 0, one_exponential = 0, steps = 0, updates = 0;
  long linear_setpoints = 0, no_pull = 0, direct_setpoints = 0, maximiser_checks = 0;
  long fits = 0, fits_ok = 0, window_updates = 0;
  long kalman_samples = 0, kalman_valid = 0;
};

// A random sensor sample: every channel uniform within +-10 % of a tractor's value at
// 2 m/s (so that runs of valid estimates occur), and one in 64 samples with one channel
// drawn anywhere, specials included.
template <typename T>
rt::EstimatorInput<T> random_sample(std::mt19937_64& rng) {
  const auto near = [&](T x) {
    return x * (T(0.9) + T(0.2) * static_cast<T>(std::uniform_real_distribution<double>(0, 1)(rng)));
  };
  rt::EstimatorInput<T> in{};
  for (int j = 0; j < rt::kWheelCount; ++j) {
    in.torque[j] = near(T(2500));
    in.omega[j] = near(T(3));
  }
  in.speed = near(T(2));
  in.front_load[0] = near(T(15000));
  in.front_load[1] = near(T(15000));
  in.draft = near(T(20000));
  if (rng() % 64 == 0) {
    T* channels[] = {&in.torque[0], &in.omega[1], &in.speed, &in.front_load[0], &in.draft, &in.pitch, &in.accel_z};
    *channels[rng() % 7] = draw<T>(rng, T(-1e4), T(1e5));
  }
  return in;
}

// Noise levels of that spread: the filter must not flag every sample as a change.
template <typename T>
rt::KalmanTuning<T> random_sample_tuning() {
  rt::KalmanTuning<T> t;
  t.wheel_speed_noise = T(0.2);
  t.speed_noise = T(0.15);
  t.torque_noise = T(150);
  t.load_noise = T(900);
  t.draft_noise = T(1200);
  return t;
}

template <typename T>
bool kalman_ok(const rt::KalmanTractionEstimator<T>& est, const rt::Estimate<T>& e, long i) {
  bool ok = true;
  if (!e.ok()) {
    ok = e.slip == T(0) && e.kappa == T(0) && e.rho_e == T(0);
  } else {
    ok = std::isfinite(e.slip) && e.slip >= T(-1) && e.slip <= T(1) && std::isfinite(e.kappa) &&
         std::isfinite(e.rho_e) && std::isfinite(e.accel) && std::isfinite(est.kappa_variance()) &&
         est.kappa_variance() >= T(0) && est.rho_e_variance() >= T(0);
    for (int j = 0; j < rt::kWheelCount; ++j) ok = ok && std::isfinite(e.mu[j]);
  }
  if (!ok)
    std::printf("kalman sample %ld: status bits %#x, slip %g, kappa %g, rho_e %g\n", i, static_cast<unsigned>(e.status.bits()),
                static_cast<double>(e.slip), static_cast<double>(e.kappa), static_cast<double>(e.rho_e));
  return ok;
}

constexpr int kWindow = 16;

// A look-up: UPD_CON = 1 with a finite index in [1, n], finite q and kappa'.
template <typename T>
bool lookup_ok(const rt::LookupResult<T>& look, T n, long i) {
  if (!look.upd_con()) return true;
  const rt::CurveParams<T>& q = look.params;
  if (std::isfinite(look.index) && look.index >= T(1) && look.index <= n && std::isfinite(look.kappa_prime) &&
      std::isfinite(q.a0) && std::isfinite(q.c0) && std::isfinite(q.b0) && std::isfinite(q.c1) &&
      std::isfinite(q.b1) && std::isfinite(q.d))
    return true;
  std::printf("look-up %ld: index %g outside [1, %g] or a figure not finite\n", i, static_cast<double>(look.index),
              static_cast<double>(n));
  return false;
}

// A supervisor step's output: finite; a new set-point in [0, s1] when it updated, the
// previous one otherwise.
template <typename T>
bool step_ok(const rt::SupervisorOutput<T>& out, T previous, T s1, long i, const char* which) {
  const bool updated = out.event == rt::Event::kUpdated;
  if (!std::isfinite(out.setpoint) || (updated && !(out.setpoint >= T(0) && out.setpoint <= s1)) ||
      (!updated && out.setpoint != previous)) {
    std::printf("%s supervisor step %ld: set-point %g (previous %g, event %s)\n", which, i,
                static_cast<double>(out.setpoint), static_cast<double>(previous), rt::event_name(out.event));
    return false;
  }
  return true;
}

template <typename T>
bool run(long count, std::uint64_t seed, Counts& c) {
  static const auto family = rt::Family<T>::make(rt::generated_calibration<T>());
  static const auto linear = rt::Family<T>::make(rt::testing::linear_family().cast<T>());
  if (!family.ok() || !linear.ok()) {
    std::printf("a family is rejected: compiled-in %s, linear %s\n", rt::status_name(family.status()),
                rt::status_name(linear.status()));
    return false;
  }
  const T s1 = family.slip_max();
  const T n = static_cast<T>(family.size());
  std::mt19937_64 rng(seed);
  rt::SupervisorConfig<T> config;
  rt::SupervisorState<T> state = rt::supervisor_start(config);
  rt::SupervisorConfig<T> window_config;
  window_config.identification = rt::Identification::kWindow;
  rt::SupervisorState<T, kWindow> window_state = rt::supervisor_start<kWindow>(window_config);
  rt::PointWindow<T, kWindow> window, raw_window;
  rt::EstimatorConfig<T> estimator_config;
  estimator_config.sample_time = T(0.001);
  estimator_config.mass = T(6400);
  for (auto& w : estimator_config.wheel) w = {{T(0.8), T(0.6), T(1.2)}, T(12), T(0.04)};
  rt::KalmanTractionEstimator<T> kalman(estimator_config, random_sample_tuning<T>());
  if (!kalman.configured()) {
    std::printf("the Kalman estimator rejects a valid configuration\n");
    return false;
  }
  for (long i = 0; i < count; ++i) {
    if (i % 4 == 0) {
      const rt::Estimate<T> e = kalman.update(random_sample<T>(rng));
      ++c.kalman_samples;
      c.kalman_valid += e.ok();
      if (!kalman_ok(kalman, e, i)) return false;
    }
    const rt::OperatingPoint<T> op{draw<T>(rng, T(-0.1), T(0.6)), draw<T>(rng, T(-0.2), T(0.9)),
                                   draw<T>(rng, T(-0.05), T(0.3))};
    const auto look = rt::lookup_curve(family, op, (i & 1) ? rt::LookupMethod::kScan : rt::LookupMethod::kHalley);
    ++c.lookups;
    if (!lookup_ok(look, n, i)) return false;
    // The linear model's family (every 4th input), at points of every soil (kappa down to
    // -0.6 at rho_e up to 1: soils with no pull at any slip among them).
    if (i % 4 == 1) {
      const rt::OperatingPoint<T> lp{draw<T>(rng, T(0), T(0.5)), draw<T>(rng, T(-0.6), T(0.6)),
                                     draw<T>(rng, T(0), T(1))};
      const auto ll = rt::lookup_curve(linear, lp);
      if (!lookup_ok(ll, T(linear.size()), i)) return false;
      if (ll.upd_con()) {
        rt::SetpointOptions<T> opt;
        opt.method = (i & 2) ? rt::SearchMethod::kGoldenSection : rt::SearchMethod::kHalley;
        const rt::SetpointInput<T> in{ll.params, lp.rho_e, draw<T>(rng, T(0), T(0.1)), draw<T>(rng, T(0), T(1)), s1};
        const auto r = rt::optimal_setpoint<T>(in, opt);
        if (!chk::setpoint_ok(r, s1, i, "linear")) return false;
        if (r.status == rt::Status::kOk) {
          ++c.linear_setpoints;
          ++c.maximiser_checks;
          T most = -std::numeric_limits<T>::infinity();  // the largest kappa on a grid
          for (int k = 0; k <= 64; ++k) most = std::max(most, rt::kappa_prime(ll.params, s1 * T(k) / T(64)) - lp.rho_e);
          c.no_pull += most < T(0);
          if (!chk::maximises(in, r, opt.tolerance, i, "linear")) return false;
        }
      }
    }
    // A curve drawn directly (every 4th input): any q, rho_e, rho_i (denormal ones among them).
    if (i % 4 == 3) {
      rt::SetpointInput<T> in{
          rt::CurveParams<T>{draw<T>(rng, T(0), T(1)), draw<T>(rng, T(0), T(1)), draw<T>(rng, T(0), T(60)),
                             (i & 4) ? draw<T>(rng, T(0), T(0.2)) : T(0), (i & 4) ? draw<T>(rng, T(0), T(10)) : T(0),
                             (i & 8) ? draw<T>(rng, T(0), T(0.4)) : T(0)},
          draw<T>(rng, T(0), T(0.5)), draw<T>(rng, T(0), T(0.1)), draw<T>(rng, T(0), T(1)), s1};
      // One in four: a bias-free curve (kappa'(0) = 0 exactly: dyadic c0, c1) without rolling
      // resistance, D(0) = 0, where eta_t = 0 / 0 unless s0 skips it.
      if ((i & 48) == 48) {
        const auto dyadic = [](T x) { return std::ldexp(std::round(std::ldexp(x, 10)), -10); };
        in.params.c0 = dyadic(in.params.c0);
        in.params.c1 = dyadic(in.params.c1);
        in.params.a0 = in.params.c0 + in.params.c1;
        in.rho_e = in.rho_i = T(0);
        if (i & 64) in.sigma = T(0);
      }
      const auto r = rt::optimal_setpoint<T>(in);
      ++c.direct_setpoints;
      if (!chk::setpoint_ok(r, s1, i, "direct")) return false;
    }
    if (look.upd_con()) {
      ++c.upd_con;
      rt::SetpointOptions<T> opt;
      opt.method = (i & 2) ? rt::SearchMethod::kGoldenSection : rt::SearchMethod::kHalley;
      const rt::SetpointInput<T> sp_in{look.params, op.rho_e, draw<T>(rng, T(0), T(0.1)), draw<T>(rng, T(0), T(1)), s1};
      const auto r = rt::optimal_setpoint<T>(sp_in, opt);
      // The compiled-in family's one-exponential search on the same problem: the same
      // status, a set-point in range.
      if (rt::fits_terms<0u>(look.params)) {
        const auto r0 = rt::optimal_setpoint<T, 0u>(sp_in, opt);
        ++c.one_exponential;
        if (r0.status != r.status) {
          std::printf("set-point %ld: one-exponential search %s, %g; Halley's %s\n", i, rt::status_name(r0.status),
                      static_cast<double>(r0.setpoint), rt::status_name(r.status));
          return false;
        }
        if (!chk::setpoint_ok(r0, s1, i, "one-exponential")) return false;
        if (r0.status == rt::Status::kOk && i % 16 == 0 && !chk::maximises(sp_in, r0, opt.tolerance, i, "one-exponential"))
          return false;
      }
      if (!chk::setpoint_ok(r, s1, i, "compiled-in")) return false;
      if (r.status == rt::Status::kOk) {
        ++c.setpoints;
        if (i % 16 == 0) {
          ++c.maximiser_checks;
          if (!chk::maximises(sp_in, r, opt.tolerance, i, "compiled-in")) return false;
        }
      }
    }
    if (i % 64 == 0) {  // the operator changes the strategy now and then
      config.sigma = window_config.sigma = draw<T>(rng, T(0), T(1));
      config.rho_i = window_config.rho_i = draw<T>(rng, T(0), T(0.1));
    }
    const rt::Measurement<T> m{op.slip, op.kappa, op.rho_e, (rng() % 8) != 0 ? rt::Status::kOk : rt::Status::kNoEstimate};
    const T dt = draw<T>(rng, T(0), T(0.05));
    const T previous = state.setpoint;
    const auto out = rt::supervisor_step(family, config, state, dt, m);
    ++c.steps;
    c.updates += out.event == rt::Event::kUpdated;
    if (!step_ok(out, previous, s1, i, "single-point")) return false;
    const T window_previous = window_state.setpoint;
    const auto window_out = rt::supervisor_step(family, window_config, window_state, dt, m);
    c.window_updates += window_out.event == rt::Event::kUpdated;
    if (!step_ok(window_out, window_previous, s1, i, "window")) return false;

    // Two windows: every point (fits mostly refuse them), and only those check_point
    // accepts, as the supervisor keeps them.
    const rt::WindowPoint<T> p{op.slip, op.kappa + op.rho_e, op.rho_e};
    raw_window.push(p);
    if (rt::check_point(p, s1) == rt::Status::kOk) window.push(p);
    if (i % 64 == 63) {
      const auto fit = rt::fit_window(family, (i & 64) ? raw_window : window);
      ++c.fits;
      if (fit.ok()) {
        ++c.fits_ok;
        if (!(std::isfinite(fit.index) && fit.index >= T(1) && fit.index <= n && fit.rho_e >= T(0) &&
              fit.rho_e <= T(rt::kMaxRho) && fit.used >= rt::WindowFitOptions<T>{}.min_points &&
              std::isfinite(fit.rms) && fit.rms >= T(0) && std::isfinite(fit.kappa_error) &&
              fit.kappa_error >= T(0))) {
          std::printf("window fit %ld: index %g, rho_e %g, used %d, rms %g\n", i, static_cast<double>(fit.index),
                      static_cast<double>(fit.rho_e), fit.used, static_cast<double>(fit.rms));
          return false;
        }
      }
    }
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  // TRACTION_TEST_SIZE=small (the sanitizer run): a tenth of the inputs, every check kept.
  const long count = (argc > 1 ? std::atol(argv[1]) : 10000000L) / (traction::test::small_size() ? 10 : 1);
  Counts d, f;
  const bool ok_d = run<double>(count / 2, 1, d);
  const bool ok_f = ok_d && run<float>(count - count / 2, 2, f);
  for (const auto& [name, c] : {std::pair<const char*, Counts&>{"double", d}, {"float", f}}) {
    std::printf("%-6s: %ld look-ups (%ld with UPD_CON = 1, %ld of them searched both ways: the same status), %ld set-points, "
                "%ld on the linear family (%ld with no pull at any slip), %ld on drawn curves, %ld checked against a grid "
                "of J, %ld supervisor steps (%ld updates; window supervisor: %ld updates), %ld window fits (%ld kOk), "
                "%ld Kalman samples (%ld valid)\n",
                name, c.lookups, c.upd_con, c.one_exponential, c.setpoints, c.linear_setpoints, c.no_pull,
                c.direct_setpoints, c.maximiser_checks, c.steps, c.updates, c.window_updates, c.fits, c.fits_ok,
                c.kalman_samples, c.kalman_valid);
  }
  const bool ok = ok_d && ok_f;
  std::printf("%d passed, %d failed\n", ok ? 1 : 0, ok ? 0 : 1);
  return ok ? 0 : 1;
}
