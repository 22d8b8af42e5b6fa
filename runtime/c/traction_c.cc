// The C interface (traction/c/traction.h) over the C++ runtime: conversions of plain C
// structs to and from the runtime's types, and nothing else, so that the math has one
// definition. Built with -fno-exceptions -fno-rtti and without anything of the C++
// library that needs linking (placement new is inline), so a C program links it with
// the C compiler's driver.
#include "traction/c/traction.h"

#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>

#include "traction/runtime/estimator.hpp"
#include "traction/runtime/family.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/runtime/supervisor.hpp"

namespace rt = traction::runtime;

namespace {

template <unsigned Terms>
using FamilyF = rt::Family<float, Terms>;
using StateF = rt::SupervisorState<float>;
using EstimatorF = rt::TractionEstimator<float>;

// Each object sits behind a header in the caller's storage: a magic word written when
// it was constructed there (zeroed or foreign storage is refused, not read as an
// object) and, for a family, the curve terms it evaluates.
struct Header {
  std::uint32_t magic;
  std::uint32_t terms;
};
constexpr std::uint32_t kFamilyMagic = 0x74724631u;     // "trF1"
constexpr std::uint32_t kEstimatorMagic = 0x74724531u;  // "trE1"
constexpr std::size_t kObjectOffset = 8;

template <class T, class Opaque>
constexpr bool fits() {
  return kObjectOffset + sizeof(T) <= sizeof(Opaque) && alignof(T) <= kObjectOffset &&
         alignof(T) <= alignof(Opaque) && std::is_trivially_destructible_v<T>;
}
static_assert(sizeof(Header) == kObjectOffset);
static_assert(fits<FamilyF<rt::kAllTerms>, decltype(traction_family::opaque)>(), "traction_family is too small");
static_assert(sizeof(StateF) <= sizeof(traction_supervisor_state::opaque) &&
                  alignof(StateF) <= alignof(decltype(traction_supervisor_state::opaque)) &&
                  std::is_trivially_copyable_v<StateF>,
              "traction_supervisor_state is too small");
static_assert(fits<EstimatorF, decltype(traction_estimator::opaque)>(), "traction_estimator is too small");

static_assert(TRACTION_PARAM_COUNT == rt::kParamCount && TRACTION_WHEEL_COUNT == rt::kWheelCount);
static_assert(TRACTION_TYRE_OVERLOAD + 1 == rt::kStatusCount, "traction_status has one value per Status");
static_assert(TRACTION_BELOW_FAMILY == static_cast<int>(rt::Status::kBelowFamily) &&
              TRACTION_NO_ESTIMATE == static_cast<int>(rt::Status::kNoEstimate) &&
              TRACTION_WARMING_UP == static_cast<int>(rt::Status::kWarmingUp));
static_assert(TRACTION_HOLDING == static_cast<int>(rt::Phase::kHolding) &&
              TRACTION_EVENT_REJECTED == static_cast<int>(rt::Event::kRejected) &&
              TRACTION_TRIGGER_STRATEGY == static_cast<int>(rt::Trigger::kStrategy));

template <class Opaque>
const Header* header_of(const Opaque& o) {
  return std::launder(reinterpret_cast<const Header*>(o.bytes));
}
template <class T, class Opaque>
T* object_of(Opaque& o) {
  return std::launder(reinterpret_cast<T*>(o.bytes + kObjectOffset));
}
template <class T, class Opaque>
const T* object_of(const Opaque& o) {
  return std::launder(reinterpret_cast<const T*>(o.bytes + kObjectOffset));
}

// Calls fn with the family as the Family type of its terms (the way the C++ firmware's
// GeneratedFamily evaluates only the terms its table has), or returns `refused` for
// storage that holds no family.
template <class R, class Fn>
R with_family(const traction_family* f, R refused, Fn fn) {
  if (f == nullptr || header_of(f->opaque)->magic != kFamilyMagic) return refused;
  switch (header_of(f->opaque)->terms) {
    case 0u: return fn(*object_of<FamilyF<0u>>(f->opaque));
    case rt::kTermSecondExp: return fn(*object_of<FamilyF<rt::kTermSecondExp>>(f->opaque));
    case rt::kTermLinear: return fn(*object_of<FamilyF<rt::kTermLinear>>(f->opaque));
    default: return fn(*object_of<FamilyF<rt::kAllTerms>>(f->opaque));
  }
}

template <class F>
struct TermsOf;
template <unsigned Terms>
struct TermsOf<FamilyF<Terms>> {
  static constexpr unsigned value = Terms;
};

template <unsigned Terms>
traction_status make_family(traction_family* f, const rt::Calibration<float>& cal) {
  FamilyF<Terms>* family = ::new (f->opaque.bytes + kObjectOffset) FamilyF<Terms>(FamilyF<Terms>::make(cal));
  ::new (f->opaque.bytes) Header{kFamilyMagic, Terms};
  return static_cast<traction_status>(family->status());
}

traction_status c_status(rt::Status s) { return static_cast<traction_status>(s); }

// A C caller may pass any int as an enum; the underlying type may be unsigned (ARM EABI).
bool known_status(traction_status s) {
  const long v = static_cast<long>(s);
  return v >= 0 && v < rt::kStatusCount;
}

traction_curve c_curve(const rt::CurveParams<float>& q) { return {q.a0, q.c0, q.b0, q.c1, q.b1, q.d}; }

bool same_text(const char* a, const char* b) {
  while (*a != '\0' && *a == *b) ++a, ++b;
  return *a == *b;
}

bool known_model(const char* model) {
  return model != nullptr && (same_text(model, rt::model_name(rt::CurveModel::kTwoExponential)) ||
                              same_text(model, rt::model_name(rt::CurveModel::kTwoExponentialLinear)));
}

rt::SupervisorConfig<float> cpp_config(const traction_supervisor_config& c) {
  rt::SupervisorConfig<float> out;
  out.sigma = c.sigma;
  out.rho_i = c.rho_i;
  out.conventional_setpoint = c.conventional_setpoint;
  out.collection_time = c.collection_time;
  out.delta_kappa = c.delta_kappa;
  out.hold_time = c.hold_time;
  return out;
}

}  // namespace

extern "C" {

const char* traction_status_name(traction_status status) {
  if (!known_status(status)) return "unknown";
  return rt::status_name(static_cast<rt::Status>(status));
}

traction_status traction_family_init(traction_family* family, const traction_table* table) {
  if (family == nullptr) return TRACTION_OUT_OF_RANGE;
  rt::Calibration<float> cal{};  // n = 0: refused by make()
  const bool readable =
      table != nullptr && table->schema_version == TRACTION_SCHEMA_VERSION && known_model(table->model);
  if (readable) {
    for (int i = 0; i < rt::kParamCount; ++i)
      for (int j = 0; j < rt::kSubparamsPerParam; ++j) cal.sub[i][j] = table->subparameters[i][j];
    cal.n = table->curve_count;
    cal.s1 = table->slip_max;
  }
  // The fewest terms that hold the table, as generated_terms() chooses for the C++ header.
  const traction_status made = cal.fits_terms<0u>()                 ? make_family<0u>(family, cal)
                               : cal.fits_terms<rt::kTermSecondExp>() ? make_family<rt::kTermSecondExp>(family, cal)
                               : cal.fits_terms<rt::kTermLinear>()  ? make_family<rt::kTermLinear>(family, cal)
                                                                    : make_family<rt::kAllTerms>(family, cal);
  return readable ? made : TRACTION_OUT_OF_RANGE;
}

traction_status traction_family_status(const traction_family* family) {
  return with_family(family, TRACTION_INVALID_FAMILY, [](const auto& f) { return c_status(f.status()); });
}

float traction_family_slip_max(const traction_family* family) {
  return with_family(family, 0.0f, [](const auto& f) { return f.ok() ? f.slip_max() : 0.0f; });
}

traction_lookup_result traction_lookup(const traction_family* family, float slip, float kappa, float rho_e) {
  traction_lookup_result refused{};
  refused.status = TRACTION_INVALID_FAMILY;
  return with_family(family, refused, [&](const auto& f) {
    const rt::LookupResult<float> r = rt::lookup_curve(f, rt::OperatingPoint<float>{slip, kappa, rho_e});
    traction_lookup_result out{};
    out.status = c_status(r.status);
    out.index = r.index;
    out.params = c_curve(r.params);
    out.kappa_prime = r.kappa_prime;
    return out;
  });
}

traction_setpoint_result traction_setpoint(const traction_family* family, const traction_curve* q, float rho_e,
                                           float rho_i, float sigma) {
  traction_setpoint_result refused{};
  refused.status = TRACTION_INVALID_FAMILY;
  return with_family(family, refused, [&](const auto& f) {
    traction_setpoint_result out{};
    if (!f.ok()) {
      out.status = TRACTION_INVALID_FAMILY;
      return out;
    }
    if (q == nullptr) {
      out.status = TRACTION_OUT_OF_RANGE;
      return out;
    }
    constexpr unsigned terms = TermsOf<std::decay_t<decltype(f)>>::value;
    const rt::SetpointInput<float> in{{q->a0, q->c0, q->b0, q->c1, q->b1, q->d}, rho_e, rho_i, sigma, f.slip_max()};
    const rt::SetpointResult<float> r = rt::optimal_setpoint<float, terms>(in);
    out.status = c_status(r.status);
    out.setpoint = r.setpoint;
    out.s0 = r.s0;
    out.kappa = r.kappa;
    out.efficiency = r.efficiency;
    out.objective = r.objective;
    return out;
  });
}

void traction_supervisor_config_default(traction_supervisor_config* config) {
  if (config == nullptr) return;
  const rt::SupervisorConfig<float> d;
  *config = {d.sigma, d.rho_i, d.conventional_setpoint, d.collection_time, d.delta_kappa, d.hold_time};
}

void traction_supervisor_start(const traction_supervisor_config* config, traction_supervisor_state* state) {
  if (state == nullptr) return;
  ::new (state->opaque.bytes) StateF(config == nullptr ? StateF{} : rt::supervisor_start(cpp_config(*config)));
}

traction_supervisor_output traction_supervisor_step(const traction_family* family,
                                                    const traction_supervisor_config* config,
                                                    traction_supervisor_state* state, float dt, float slip,
                                                    float kappa, float rho_e, traction_status estimate_status) {
  traction_supervisor_output refused{};
  refused.event = TRACTION_EVENT_REJECTED;
  refused.status = TRACTION_INVALID_CONFIG;
  if (config == nullptr || state == nullptr) return refused;
  refused.status = TRACTION_INVALID_FAMILY;
  StateF* s = std::launder(reinterpret_cast<StateF*>(state->opaque.bytes));
  refused.setpoint = s->setpoint;
  refused.phase = static_cast<traction_phase>(s->phase);
  const rt::Measurement<float> m{slip, kappa, rho_e,
                                 known_status(estimate_status) ? static_cast<rt::Status>(estimate_status)
                                                               : rt::Status::kNoEstimate};
  return with_family(family, refused, [&](const auto& f) {
    const rt::SupervisorOutput<float> r = rt::supervisor_step(f, cpp_config(*config), *s, dt, m);
    traction_supervisor_output out{};
    out.setpoint = r.setpoint;
    out.phase = static_cast<traction_phase>(r.phase);
    out.event = static_cast<traction_event>(r.event);
    out.status = c_status(r.status);
    out.trigger = static_cast<traction_trigger>(r.trigger);
    return out;
  });
}

void traction_estimator_config_default(traction_estimator_config* config) {
  if (config == nullptr) return;
  const rt::EstimatorConfig<float> d;
  *config = {};
  config->sample_time = d.sample_time;
  config->mass = d.mass;
  config->cutoff_hz = d.cutoff_hz;
  config->standstill_speed = d.standstill_speed;
  config->settle_time = d.settle_time;
  config->min_load = d.min_load;
  config->gravity = d.gravity;
}

traction_status traction_estimator_init(traction_estimator* estimator, const traction_estimator_config* config) {
  if (estimator == nullptr) return TRACTION_INVALID_CONFIG;
  rt::EstimatorConfig<float> c;  // a null config: the default one, which is refused (no mass)
  if (config != nullptr) {
    c.sample_time = config->sample_time;
    c.mass = config->mass;
    for (int j = 0; j < rt::kWheelCount; ++j) {
      const traction_wheel& w = config->wheel[j];
      c.wheel[j] = {{w.r0, w.width, w.pressure}, w.inertia, w.rho_i};
    }
    c.cutoff_hz = config->cutoff_hz;
    c.standstill_speed = config->standstill_speed;
    c.settle_time = config->settle_time;
    c.min_load = config->min_load;
    c.gravity = config->gravity;
  }
  const EstimatorF* e = ::new (estimator->opaque.bytes + kObjectOffset) EstimatorF(c);
  ::new (estimator->opaque.bytes) Header{kEstimatorMagic, 0u};
  return e->configured() ? TRACTION_OK : TRACTION_INVALID_CONFIG;
}

traction_estimate traction_estimator_step(traction_estimator* estimator, const traction_estimator_input* in) {
  traction_estimate out{};
  if (estimator == nullptr || in == nullptr || header_of(estimator->opaque)->magic != kEstimatorMagic) {
    out.status = TRACTION_INVALID_CONFIG;
    out.status_bits = rt::StatusSet(rt::Status::kInvalidConfig).bits();
    return out;
  }
  rt::EstimatorInput<float> x{};
  for (int j = 0; j < rt::kWheelCount; ++j) {
    x.torque[j] = in->torque[j];
    x.omega[j] = in->omega[j];
  }
  x.speed = in->speed;
  x.front_load[0] = in->front_load[0];
  x.front_load[1] = in->front_load[1];
  x.draft = in->draft;
  x.draft_vertical = in->draft_vertical;
  x.accel_z = in->accel_z;
  x.pitch = in->pitch;
  const rt::Estimate<float> e = object_of<EstimatorF>(estimator->opaque)->update(x);
  out.slip = e.slip;
  out.kappa = e.kappa;
  out.rho_e = e.rho_e;
  for (int j = 0; j < rt::kWheelCount; ++j) {
    out.wheel_slip[j] = e.wheel_slip[j];
    out.mu[j] = e.mu[j];
    out.load[j] = e.load[j];
    out.radius[j] = e.radius[j];
  }
  out.accel = e.accel;
  out.status_bits = e.status.bits();
  out.status = c_status(e.status.first());
  return out;
}

}  // extern "C"
