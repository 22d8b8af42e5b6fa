// Compiled by tests/estimator.tests.cmake under the embedded rules of runtime/ (no
// exceptions, no RTTI, and for the Cortex-M4F cross compiler, no double promotion):
// instantiates every template of the estimator headers (the Butterworth chain and the
// Kalman filter) in float and double.

#include "traction/runtime/estimator.hpp"
#include "traction/runtime/kalman.hpp"

namespace rt = traction::runtime;

template <typename T>
T probe(const rt::EstimatorConfig<T>& config, const rt::EstimatorInput<T>& in) {
  rt::TractionEstimator<T> est(config);
  const rt::Estimate<T> e = est.update(in);
  est.reset();
  const rt::SlipResult<T> s = rt::wheel_slip(in.speed, in.omega[0], T(0.7));
  const rt::TyreResult<T> r = rt::TyreModel<T>::from({T(0.8), T(0.467), T(1.2)}).dynamic_radius(T(2e4));
  const rt::RearLoads<T> l = rt::rear_wheel_loads(rt::LoadBalance<T>{T(6500), T(1e4), T(1e4)});
  rt::KalmanTractionEstimator<T> kalman(config, rt::KalmanTuning<T>{});
  const rt::Estimate<T> k = kalman.update(in);
  kalman.reset();
  const T variance = kalman.kappa_variance() + kalman.rho_e_variance();
  return e.ok() && k.ok() ? e.kappa + k.kappa + variance + s.slip + r.value + l.left : T(0);
}

template float probe<float>(const rt::EstimatorConfig<float>&, const rt::EstimatorInput<float>&);
#ifndef PROBE_FLOAT_ONLY
template double probe<double>(const rt::EstimatorConfig<double>&, const rt::EstimatorInput<double>&);
#endif
