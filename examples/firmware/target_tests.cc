// The target test image: runs on the emulated Cortex-M4F (scripts/run-firmware-qemu,
// with -icount shift=0) and reports over semihosting, floats as the hex of their bits,
// for traction_firmware_check on the host:
//
//   counter OVERHEAD SPIN100 SPIN1000
//       instructions counted around nothing and around an assembler loop of 2 x 100 and
//       2 x 1000 instructions: the check that the counter counts instructions.
//   s STEP EVENT PHASE INSTRUCTIONS STACK
//       every supervisor_step of the example's scenario (controller_step), its event
//       and phase, the instructions it executed and the stack it reached (bytes).
//   p I KIND LOOKUP SEARCH SLIP KAPPA RHO_E RHO_I SIGMA LSTATUS INDEX SSTATUS SETPOINT
//     INSTRUCTIONS STACK
//       one look-up + set-point in float at a pseudo-random operating point (KIND 0: the
//       kinds of tests/invariants/runtime_invariants.cc, NaN, infinities, denormals,
//       huge values, any bit pattern, plausible values; KIND 1: a point on a random
//       curve of the family at a random allowed slip), the methods, the inputs, the
//       statuses and results (SSTATUS 255: not attempted, the look-up failed).
//   q ...  (the fields of p)
//       the same for 1000 points on a family with both exponentials
//       (firmware::with_second_exponential, Family<float> with every term): the cost and
//       the float-vs-double agreement of the generic path.
//   end
//
// The instruction counter is TIM2 of the emulated STM32F405: qemu clocks it at 1 GHz of
// virtual time, and -icount shift=0 advances virtual time 1 ns per instruction, so it
// counts executed instructions (not cycles: qemu is not cycle-accurate; DWT_CYCCNT reads
// 0 there). The stack reached is found by painting the stack below the caller and
// looking for the deepest word overwritten.
//
// With the semihosting argument "trace" the stack is not painted (STACK 0) and of the
// sweep only the Newton + Newton points are run and reported (the others are drawn, so
// that the points are the same, but skipped): for the instruction trace of
// scripts/firmware-cost, which thus covers every default-method point of the sweep.

#include <cstdint>
#include <cstring>
#include <limits>

#include <traction/runtime/attributes.hpp>

#include "scenario.hpp"
#include "semihosting.hpp"

namespace {

namespace rt = firmware::rt;
namespace sh = firmware::semihosting;

volatile std::uint32_t& reg(std::uint32_t address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}
constexpr std::uint32_t kTim2 = 0x40000000u;

void counter_start() {
  reg(0x40023840u) |= 1u;           // RCC_APB1ENR: TIM2 clock
  reg(kTim2 + 0x28) = 0;            // PSC: no prescaler
  reg(kTim2 + 0x2C) = 0xFFFFFFFFu;  // ARR: full 32-bit range
  reg(kTim2 + 0x14) = 1;            // EGR: load PSC
  reg(kTim2 + 0x00) = 1;            // CR1: count
}

}  // namespace

// The boundary of every measured region (scripts/firmware-cost finds its address).
extern "C" TRACTION_NOINLINE std::uint32_t firmware_counter() { return reg(kTim2 + 0x24); }

namespace {

// 2 n instructions.
TRACTION_NOINLINE void spin(std::uint32_t n) {
  asm volatile("1: subs %0, #1\n bne 1b" : "+r"(n) : : "cc");
}

// Stack painting below the caller's stack pointer `sp`: the window's top kGuard bytes
// are left to paint()'s and deepest()'s own frames (none: they are leaf functions).
constexpr std::uint32_t kWindow = 2048;
constexpr std::uint32_t kGuard = 64;
constexpr std::uint32_t kPaint = 0xA5C3E1F0u;

TRACTION_NOINLINE void paint(std::uint32_t sp) {
  for (std::uint32_t a = sp - kWindow; a < sp - kGuard; a += 4) reg(a) = kPaint;
}
// Bytes below sp down to the deepest overwritten word (kWindow: the window overflowed).
TRACTION_NOINLINE std::uint32_t deepest(std::uint32_t sp) {
  for (std::uint32_t a = sp - kWindow; a < sp - kGuard; a += 4)
    if (reg(a) != kPaint) return sp - a;
  return 0;
}

inline std::uint32_t stack_pointer() {
  std::uint32_t sp;
  asm volatile("mov %0, sp" : "=r"(sp));
  return sp;
}

std::uint32_t g_overhead = 0;
bool g_trace = false;  // the semihosting argument "trace": no stack painting, Newton + Newton points only

std::uint32_t u(rt::Status s) { return static_cast<std::uint32_t>(s); }

// xorshift32: a deterministic stream without a C library.
struct Rng {
  std::uint32_t x;
  std::uint32_t next() {
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    return x;
  }
  float uniform(float lo, float hi) { return lo + (hi - lo) * (static_cast<float>(next() >> 8) * 0x1p-24f); }
  // As runtime_invariants' draw(): mostly plausible values, often special ones.
  float draw(float lo, float hi) {
    switch (next() % 16) {
      case 0: return std::numeric_limits<float>::quiet_NaN();
      case 1: return std::numeric_limits<float>::infinity();
      case 2: return -std::numeric_limits<float>::infinity();
      case 3: return std::numeric_limits<float>::denorm_min() * static_cast<float>(next() % 1000);
      case 4: return (next() & 1) ? 1e30f : -1e30f;
      case 5: {
        const std::uint32_t b = next();
        float v;
        std::memcpy(&v, &b, sizeof v);
        return v;
      }
      case 6: return 0.0f;
      default: return uniform(lo, hi);
    }
  }
};

struct Point {
  rt::OperatingPoint<float> op;
  float rho_i;
  float sigma;
  rt::LookupMethod lookup;
  rt::SearchMethod search;
};
// What the sweep reports of a point (the look-up's status and index, the set-point's
// status and value); the rest of the results stays in the measured function's frame,
// as it would in a control task's state.
struct PointResult {
  rt::Status look_status;
  float index;
  bool attempted;
  rt::Status status;
  float setpoint;
};

// The measured unit: one look-up and, on UPD_CON = 1, its set-point, on the family's terms.
template <typename Family>
TRACTION_NOINLINE PointResult lookup_and_setpoint(const Family& family, const Point& p) {
  const rt::LookupResult<float> look = rt::lookup_curve(family, p.op, p.lookup);
  if (!look.upd_con()) return PointResult{look.status, look.index, false, rt::Status::kOk, 0.0f};
  rt::SetpointOptions<float> opt;
  opt.method = p.search;
  const rt::SetpointResult<float> sp = rt::optimal_setpoint<float, Family::terms()>(
      {look.params, p.op.rho_e, p.rho_i, p.sigma, family.slip_max()}, opt);
  return PointResult{look.status, look.index, true, sp.status, sp.setpoint};
}

// KEY "p" for the compiled-in family, "q" for with_second_exponential's.
template <typename Family>
void sweep(const Family& family, std::uint32_t count, const char* key) {
  Rng rng{0x9E3779B9u};
  sh::Line line;
  const float n = static_cast<float>(family.size());
  for (std::uint32_t i = 0; i < count; ++i) {
    Point p{};
    const std::uint32_t kind = i & 1u;
    if (kind == 0) {
      p.op = {rng.draw(-0.1f, 0.6f), rng.draw(-0.2f, 0.9f), rng.draw(-0.05f, 0.3f)};
      p.rho_i = rng.draw(0.0f, 0.1f);
      p.sigma = rng.draw(0.0f, 1.0f);
    } else {
      const float s = rng.uniform(family.min_slip(), family.slip_max());
      const float k = rng.uniform(1.0f, n);
      const float rho_e = rng.uniform(0.0f, 0.3f);
      p.op = {s, family.kappa_prime(k, s) - rho_e, rho_e};
      p.rho_i = rng.uniform(0.0f, 0.1f);
      p.sigma = rng.uniform(0.0f, 1.0f);
    }
    p.lookup = (i & 2u) ? rt::LookupMethod::kScan : rt::LookupMethod::kHalley;
    p.search = (i & 4u) ? rt::SearchMethod::kGoldenSection : rt::SearchMethod::kHalley;
    if (g_trace && (i & 6u) != 0) continue;

    const std::uint32_t sp = stack_pointer();
    if (!g_trace) paint(sp);
    const std::uint32_t c0 = firmware_counter();
    const PointResult r = lookup_and_setpoint(family, p);
    const std::uint32_t c1 = firmware_counter();
    const std::uint32_t depth = g_trace ? 0 : deepest(sp);

    line.text(key).dec(i).dec(kind).dec(static_cast<std::uint32_t>(p.lookup)).dec(static_cast<std::uint32_t>(p.search));
    line.bits(p.op.slip).bits(p.op.kappa).bits(p.op.rho_e).bits(p.rho_i).bits(p.sigma);
    line.dec(u(r.look_status)).bits(r.index).dec(r.attempted ? u(r.status) : 255u).bits(r.setpoint);
    line.dec(c1 - c0 - g_overhead).dec(depth).send();
  }
}

// The semihosting command line (SYS_GET_CMDLINE) is "trace" (qemu's arg=trace; without
// arg= it is the image's path).
bool trace() {
  char buf[256] = {};
  struct {
    char* data;
    std::uint32_t size;
  } block{buf, sizeof buf - 1};
  return sh::call(0x15, &block) == 0 && std::strcmp(buf, "trace") == 0;
}

}  // namespace

[[noreturn]] void app_main() {
  g_trace = trace();
  counter_start();
  sh::Line line;
  {
    const std::uint32_t a = firmware_counter();
    const std::uint32_t b = firmware_counter();
    g_overhead = b - a;
    std::uint32_t spins[2];
    const std::uint32_t n[2] = {100, 1000};
    for (int i = 0; i < 2; ++i) {
      const std::uint32_t c0 = firmware_counter();
      spin(n[i]);
      spins[i] = firmware_counter() - c0 - g_overhead;
    }
    line.text("counter").dec(g_overhead).dec(spins[0]).dec(spins[1]).send();
  }

  static firmware::Controller controller;
  const auto measured_step = [&line](firmware::Controller& c, float dt, const rt::Measurement<float>& m) {
    static std::uint32_t step = 0;
    const std::uint32_t sp = stack_pointer();
    if (!g_trace) paint(sp);
    const std::uint32_t c0 = firmware_counter();
    const rt::SupervisorOutput<float> out = firmware::controller_step(c, dt, m);
    const std::uint32_t c1 = firmware_counter();
    const std::uint32_t depth = g_trace ? 0 : deepest(sp);
    line.text("s").dec(++step).dec(static_cast<std::uint32_t>(out.event)).dec(static_cast<std::uint32_t>(out.phase))
        .dec(c1 - c0 - g_overhead).dec(depth).send();
    return out;
  };
  const firmware::ScenarioResult r = firmware::run_scenario(controller, measured_step);
  if (r.boot != rt::Status::kOk) sh::exit(1);

  sweep(controller.family, 4000u, "p");
  {
    static rt::Family<float> both;  // static: a Family is not small for the stack
    both = rt::Family<float>::make(firmware::with_second_exponential(rt::generated_calibration<float>()));
    if (!both.ok()) sh::exit(1);
    sweep(both, 1000u, "q");
  }
  line.text("end").send();
  sh::exit(0);
}
