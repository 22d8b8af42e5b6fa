// traction_firmware_check: the host side of the firmware's runs on the emulated
// Cortex-M4F. It reads what an image printed over semihosting and checks it against
// independent host computations:
//
//   traction_firmware_check scenario OUT
//       OUT from traction_firmware_example.elf: the target's scenario against the same
//       scenario run here in float (x86-64 SSE float: IEEE single like the M4F's FPU,
//       but another expf and no fused multiply-add). Statuses, events, counts and the
//       digest of every step's decisions must be equal; set-points and indices within
//       kSetpointAgreement and kIndexAgreement (below).
//   traction_firmware_check tests OUT [STACK_BOUND_FILE]
//       OUT from traction_firmware_tests.elf: the counter check, the scenario's steps
//       (events and phases equal to the host's at every step) with their instruction
//       counts and stack, and the look-up + set-point sweep against the double path
//       computed here from the same float inputs. STACK_BOUND_FILE (stack-bound.txt of
//       scripts/check-firmware: the byte count, then "end"): the static worst case of
//       the control task; the stack measured on the target must not exceed it, nor
//       kStackBudget.
//   traction_firmware_check cycles OUT REGIONS
//       REGIONS from scripts/firmware-cost (per measured region of an instruction trace
//       of the same image run with "trace": an "r INSTRUCTIONS CYCLES FAVOURABLE" line
//       (the estimate, and the TRM's favourable case beside it), then one
//       "f CYCLES CALLS FUNCTION" line per function it ran in): pairs them with OUT's
//       counts, which must be equal, and prints the cycle estimate, how it compares with
//       the 20 us target (reported, not asserted), and where the cycles of the worst
//       look-up + set-point go.
//
// Exit 0 when every check passed, 1 otherwise, 2 for unusable input (named with file
// and line).

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include <traction/runtime/attributes.hpp>
#include <traction/runtime/traction.hpp>

#include "scenario.hpp"

namespace {

namespace rt = traction::runtime;

// Agreement of the target's float scenario with the host's. The two builds run the same
// float code and differ only in rounding (newlib's expf against glibc's, and the ARM
// build fusing a * b + c into one VFMA). Each set-point is within the search tolerance
// (1e-3 in float) of the optimum on its curve, so two correct runs can differ by twice
// that; the index is found to index_tolerance (1.2e-5 for 25 curves), and rounding in f
// moves it by at most a few of those where the curves bunch together, so 1e-4.
const double kSetpointAgreement = 2.0 * static_cast<double>(rt::default_setpoint_tolerance<float>());
constexpr double kIndexAgreement = 1e-4;
// The float path against the double path over the sweep: the float set-point tolerance
// the runtime states (setpoint.hpp).
const double kFloatVsDouble = static_cast<double>(rt::default_setpoint_tolerance<float>());
// A status may differ between float and double only where the deciding quantity (the
// family's spread against min_spread, the point against the bottom or top curve) is
// within this of its threshold in kappa', i.e. where float rounding of f (a sum of
// terms of order 1, ~1e-7) and of the float subparameters can tip it.
constexpr double kBoundaryMargin = 1e-5;
constexpr std::uint32_t kStackBudget = 1024;  // bytes, the control task's budget
constexpr double kClockHz = 168e6;            // the STM32F405's maximum clock
constexpr double kLookupSetpointBudgetUs = 20.0;

constexpr std::size_t kMaxLines = 200000;
constexpr std::size_t kMaxLineLength = 512;

struct Input {
  std::string path;
  std::vector<std::vector<std::string>> lines;
  std::vector<std::size_t> numbers;  // line numbers in the file
};

[[noreturn]] void bad(const std::string& path, std::size_t line, const std::string& what) {
  std::fprintf(stderr, "traction_firmware_check: %s:%zu: %s\n", path.c_str(), line, what.c_str());
  std::exit(2);
}

Input read_lines(const char* path) {
  Input in{path, {}, {}};
  std::FILE* f = std::fopen(path, "r");
  if (f == nullptr) bad(path, 0, "cannot open");
  char buf[kMaxLineLength + 2];
  std::size_t number = 0;
  while (std::fgets(buf, sizeof buf, f) != nullptr) {
    ++number;
    const std::size_t len = std::strlen(buf);
    if (len > kMaxLineLength) bad(path, number, "line longer than 512 characters");
    if (number > kMaxLines) bad(path, number, "more than 200000 lines");
    std::vector<std::string> fields;
    for (char* tok = std::strtok(buf, " \r\n"); tok != nullptr; tok = std::strtok(nullptr, " \r\n"))
      fields.emplace_back(tok);
    if (fields.empty()) continue;
    in.lines.push_back(std::move(fields));
    in.numbers.push_back(number);
  }
  std::fclose(f);
  if (in.lines.empty() || in.lines.back()[0] != "end")
    bad(path, number, "no \"end\" line: the image did not finish its report");
  return in;
}

// Field parsers that name the line on failure.
struct Fields {
  const Input& in;
  std::size_t i;
  int base = 10;  // of the counts: 16 in the example's report (one number format on the target)
  const std::vector<std::string>& f() const { return in.lines[i]; }
  void need(std::size_t n) const {
    if (f().size() != n) bad(in.path, in.numbers[i], "expected " + std::to_string(n) + " fields");
  }
  std::uint32_t u(std::size_t k) const {
    const std::string& s = f()[k];
    char* end = nullptr;
    const unsigned long v = std::strtoul(s.c_str(), &end, base);
    if (s.empty() || *end != '\0' || v > 0xFFFFFFFFul) bad(in.path, in.numbers[i], "not a count: " + s);
    return static_cast<std::uint32_t>(v);
  }
  std::uint32_t hex(std::size_t k) const {
    const std::string& s = f()[k];
    char* end = nullptr;
    const unsigned long v = std::strtoul(s.c_str(), &end, 16);
    if (s.size() != 8 || *end != '\0') bad(in.path, in.numbers[i], "not 8 hex digits: " + s);
    return static_cast<std::uint32_t>(v);
  }
  float bits(std::size_t k) const {
    const std::uint32_t b = hex(k);
    float v;
    std::memcpy(&v, &b, sizeof v);
    return v;
  }
  rt::Status status(std::size_t k) const {
    const std::uint32_t v = u(k);
    if (v >= static_cast<std::uint32_t>(rt::kStatusCount)) bad(in.path, in.numbers[i], "no such status");
    return static_cast<rt::Status>(v);
  }
};

struct Checker {
  int failures = 0;
  TRACTION_PRINTF(2, 3) void fail(const char* fmt, ...);
};
void Checker::fail(const char* fmt, ...) {
  std::va_list args;
  va_start(args, fmt);
  std::printf("FAIL: ");
  std::vprintf(fmt, args);
  std::printf("\n");
  va_end(args);
  ++failures;
}

firmware::ScenarioResult host_scenario() {
  static firmware::Controller controller;
  return firmware::run_scenario(controller);
}

// ---- scenario -----------------------------------------------------------------
int check_scenario(const Input& in) {
  const firmware::ScenarioResult h = host_scenario();
  Checker c;
  double worst_sp = 0, worst_k = 0;
  const auto close = [&](const char* what, float target, float host, double tol, double& worst) {
    const double d = std::fabs(static_cast<double>(target) - static_cast<double>(host));
    worst = d > worst ? d : worst;
    if (!(d <= tol)) c.fail("%s: target %.7g, host %.7g", what, static_cast<double>(target), static_cast<double>(host));
  };
  // The target's ScenarioResult from its words (arm_main.cc): every word exactly once.
  constexpr std::size_t kWords = sizeof(firmware::ScenarioResult) / 4;
  static_assert(sizeof(firmware::ScenarioResult) % 4 == 0 && std::is_trivially_copyable_v<firmware::ScenarioResult>,
                "the result travels as words");
  std::uint32_t words[kWords] = {};
  bool seen[kWords] = {};
  for (std::size_t i = 0; i < in.lines.size(); ++i) {
    const Fields f{in, i, 16};
    const std::string& key = f.f()[0];
    if (key == "result") {
      if (f.f().size() < 3) bad(in.path, in.numbers[i], "a result line without words");
      const std::size_t first = f.u(1);
      for (std::size_t k = 2; k < f.f().size(); ++k) {
        const std::size_t w = first + k - 2;
        if (w >= kWords || seen[w]) bad(in.path, in.numbers[i], "word " + std::to_string(w) + " repeated or past the result");
        seen[w] = true;
        words[w] = f.hex(k);
      }
    } else if (key != "end") {
      bad(in.path, in.numbers[i], "unknown line \"" + key + "\"");
    }
  }
  for (std::size_t w = 0; w < kWords; ++w)
    if (!seen[w]) bad(in.path, 0, "the report is incomplete: word " + std::to_string(w) + " missing");
  firmware::ScenarioResult t;
  std::memcpy(&t, words, sizeof t);
  const auto status_ok = [](rt::Status st) { return static_cast<unsigned>(st) < static_cast<unsigned>(rt::kStatusCount); };
  if (!status_ok(t.boot) || t.records < 0 || t.records > firmware::kMaxRecords)
    bad(in.path, 0, "the result's boot status or record count is out of range");
  if (t.boot != h.boot) c.fail("boot: target %s, host %s", rt::status_name(t.boot), rt::status_name(h.boot));
  for (int s = 0; s < 3; ++s) {
    close("final set-point", t.final_setpoint[s], h.final_setpoint[s], kSetpointAgreement, worst_sp);
    close("final index", t.final_index[s], h.final_index[s], kIndexAgreement, worst_k);
  }
  if (t.updates != h.updates || t.failed_updates != h.failed_updates || t.rejected_steps != h.rejected_steps ||
      t.steps != h.steps)
    c.fail("counts: target %d updates, %d failed, %d rejected of %d steps; host %d, %d, %d of %d", t.updates,
           t.failed_updates, t.rejected_steps, t.steps, h.updates, h.failed_updates, h.rejected_steps, h.steps);
  if (t.decisions != h.decisions) c.fail("decision digest: target %08x, host %08x", t.decisions, h.decisions);
  if (t.records != h.records) c.fail("target %d update attempts, host %d", t.records, h.records);
  const int records = t.records < h.records ? t.records : h.records;
  for (int i = 0; i < records; ++i) {
    const firmware::UpdateRecord& x = t.record[i];
    const firmware::UpdateRecord& r = h.record[i];
    if (!status_ok(x.status)) bad(in.path, 0, "record " + std::to_string(i) + ": no such status");
    if (x.step != r.step || x.event != r.event || x.status != r.status)
      c.fail("update attempt %d: target step %d %s %s, host step %d %s %s", i + 1, x.step, rt::event_name(x.event),
             rt::status_name(x.status), r.step, rt::event_name(r.event), rt::status_name(r.status));
    close("update set-point", x.setpoint, r.setpoint, kSetpointAgreement, worst_sp);
    close("update index", x.index, r.index, kIndexAgreement, worst_k);
  }
  std::printf("scenario on the target: %d steps, %d updates, %d failed, %d rejected, %d update attempts; "
              "decisions and statuses equal to the host's float build\n",
              h.steps, h.updates, h.failed_updates, h.rejected_steps, records);
  std::printf("largest difference to the host: set-point %.3g (allowed %.3g), index %.3g (allowed %.3g)\n", worst_sp,
              kSetpointAgreement, worst_k, kIndexAgreement);
  std::printf("%s\n", c.failures == 0 ? "PASS" : "FAIL");
  return c.failures == 0 ? 0 : 1;
}

// ---- tests --------------------------------------------------------------------
struct Stats {
  long n = 0;
  double sum = 0;
  std::uint32_t min = std::numeric_limits<std::uint32_t>::max(), max = 0;
  void add(std::uint32_t v) {
    ++n;
    sum += v;
    min = v < min ? v : min;
    max = v > max ? v : max;
  }
  void print(const char* what) const {
    if (n == 0) return;
    std::printf("  %-44s %6ld calls: instructions min %5u mean %7.0f max %5u\n", what, n, min, sum / static_cast<double>(n), max);
  }
};

bool finite_f(float x) { return std::isfinite(x); }

// Which threshold decides a look-up's status, and how far the point is from it (double).
double boundary_distance(const rt::Family<double>& fam, double s, double y) {
  if (!(s >= 0 && s <= fam.slip_max())) return std::numeric_limits<double>::infinity();
  const auto first = fam.value(1.0, s), last = fam.value(static_cast<double>(fam.size()), s);
  const double spread = last.kappa_prime - first.kappa_prime;
  double d = std::fabs(spread - fam.min_spread());
  d = std::fmin(d, std::fabs(y - first.kappa_prime));
  return std::fmin(d, std::fabs(y - last.kappa_prime));
}

int check_tests(const Input& in, long stack_bound) {
  Checker c;
  // The host's step-by-step decisions, for the per-step comparison.
  struct Decision {
    rt::Event event;
    rt::Phase phase;
  };
  std::vector<Decision> host_steps;
  {
    static firmware::Controller controller;
    firmware::run_scenario(controller, [&](firmware::Controller& ctl, float dt, const rt::Measurement<float>& m) {
      const auto out = firmware::controller_step(ctl, dt, m);
      host_steps.push_back({out.event, out.phase});
      return out;
    });
  }
  // The double references: the full form (every term), whatever the target's family holds.
  const auto fam_d = rt::Family<double>::make(rt::generated_calibration<double>());
  const auto fam_d2 = rt::Family<double>::make(firmware::with_second_exponential(rt::generated_calibration<double>()));
  // The same float code as the target's, on the host.
  const auto fam_f = rt::GeneratedFamily<float>::make(rt::generated_calibration<float>());
  const auto fam_f2 = rt::Family<float>::make(firmware::with_second_exponential(rt::generated_calibration<float>()));
  // The float set-point of the host's build of a family, or NaN without one.
  const auto host_float = [](const auto& fam, rt::LookupMethod lm, rt::SearchMethod sm, float slip, float kappa,
                             float rho_e, float rho_i, float sigma) {
    const auto lf = rt::lookup_curve(fam, rt::OperatingPoint<float>{slip, kappa, rho_e}, lm);
    rt::SetpointOptions<float> of;
    of.method = sm;
    const auto sf = rt::optimal_setpoint<float, std::decay_t<decltype(fam)>::terms()>(
        {lf.params, rho_e, rho_i, sigma, fam.slip_max()}, of);
    return sf.status == rt::Status::kOk ? sf.setpoint : std::numeric_limits<float>::quiet_NaN();
  };

  Stats collecting, tracking, replan, rejected;
  // Per sweep: "p" on the compiled-in family, "q" on the one with both exponentials.
  struct Sweep {
    const char* name;
    Stats ls_default, ls_all;
    long points = 0, upd_con = 0, setpoints = 0, status_boundary = 0, host_float_identical = 0;
    double worst = 0, worst_default = 0, worst_host_float = 0;
  };
  Sweep sweeps[2] = {{"compiled-in family (held terms dropped)", {}, {}},
                     {"family with both exponentials (every term)", {}, {}}};
  std::uint32_t stack_steps = 0, stack_points = 0;
  std::size_t steps = 0;
  bool counter_ok = false;
  if (!fam_d2.ok() || !fam_f2.ok()) c.fail("the family with both exponentials is rejected");
  for (std::size_t i = 0; i < in.lines.size(); ++i) {
    const Fields f{in, i};
    const std::string& key = f.f()[0];
    if (key == "counter") {
      f.need(4);
      const std::uint32_t overhead = f.u(1), s100 = f.u(2), s1000 = f.u(3);
      // spin(n) is 2 n loop instructions plus its call, return and argument set-up.
      counter_ok = s1000 - s100 == 1800 && s100 >= 200 && s100 <= 206;
      std::printf("counter: region overhead %u, spin(100) %u, spin(1000) %u instructions: %s\n", overhead, s100, s1000,
                  counter_ok ? "counts executed instructions exactly" : "NOT an instruction count");
      if (!counter_ok) c.fail("the counter does not count instructions");
    } else if (key == "s") {
      f.need(6);
      const std::uint32_t step = f.u(1), event = f.u(2), phase = f.u(3), n = f.u(4), stack = f.u(5);
      if (step != steps + 1 || steps >= host_steps.size()) bad(in.path, in.numbers[i], "step out of sequence");
      const Decision& d = host_steps[steps++];
      if (event != static_cast<std::uint32_t>(d.event) || phase != static_cast<std::uint32_t>(d.phase))
        c.fail("step %u: target event %u phase %u, host %s %s", step, event, phase, rt::event_name(d.event),
               rt::phase_name(d.phase));
      stack_steps = stack > stack_steps ? stack : stack_steps;
      const auto e = static_cast<rt::Event>(event);
      if (e == rt::Event::kUpdated || e == rt::Event::kUpdateFailed) replan.add(n);
      else if (e == rt::Event::kRejected) rejected.add(n);
      else if (phase == static_cast<std::uint32_t>(rt::Phase::kTracking)) tracking.add(n);
      else collecting.add(n);
    } else if (key == "p" || key == "q") {
      f.need(16);
      Sweep& w = sweeps[key == "q" ? 1 : 0];
      const rt::Family<double>& fd = key == "q" ? fam_d2 : fam_d;
      const long points = ++w.points;
      const std::uint32_t lookup = f.u(3), search = f.u(4);
      if (lookup > 1 || search > 1) bad(in.path, in.numbers[i], "no such method");
      const auto lm = static_cast<rt::LookupMethod>(lookup);
      const auto sm = static_cast<rt::SearchMethod>(search);
      const float slip = f.bits(5), kappa = f.bits(6), rho_e = f.bits(7), rho_i = f.bits(8), sigma = f.bits(9);
      const rt::Status lst = f.status(10);
      const float index = f.bits(11);
      const std::uint32_t sst_raw = f.u(12);
      const float sp = f.bits(13);
      const std::uint32_t n = f.u(14), stack = f.u(15);
      stack_points = stack > stack_points ? stack : stack_points;
      if (!finite_f(index) || !finite_f(sp)) c.fail("point %ld: NaN or infinity in the target's result", points - 1);

      // The double path from the same inputs, with the same methods.
      const auto ld = rt::lookup_curve(fd, rt::OperatingPoint<double>{slip, kappa, rho_e}, lm);
      if (ld.status != lst) {
        const double margin = boundary_distance(fd, slip, static_cast<double>(kappa) + static_cast<double>(rho_e));
        if (margin <= kBoundaryMargin) {
          ++w.status_boundary;
        } else {
          c.fail("point %ld: look-up %s on the target, %s in double (%.3g from a threshold)", points - 1,
                 rt::status_name(lst), rt::status_name(ld.status), margin);
        }
        continue;
      }
      if (!ld.upd_con()) {
        if (sst_raw != 255) c.fail("point %ld: a set-point after a failed look-up", points - 1);
        continue;
      }
      ++w.upd_con;
      rt::SetpointOptions<double> od;
      od.method = sm;
      const auto sd = rt::optimal_setpoint<double>({ld.params, rho_e, rho_i, sigma, fd.slip_max()}, od);
      if (sst_raw >= static_cast<std::uint32_t>(rt::kStatusCount)) bad(in.path, in.numbers[i], "no such status");
      const auto sst = static_cast<rt::Status>(sst_raw);
      if (sst != sd.status) {
        c.fail("point %ld: set-point %s on the target, %s in double", points - 1, rt::status_name(sst),
               rt::status_name(sd.status));
        continue;
      }
      if (sst != rt::Status::kOk) continue;
      ++w.setpoints;
      w.ls_all.add(n);
      if (lm == rt::LookupMethod::kHalley && sm == rt::SearchMethod::kHalley) w.ls_default.add(n);
      const double d = std::fabs(static_cast<double>(sp) - sd.setpoint);
      w.worst = d > w.worst ? d : w.worst;
      if (lm == rt::LookupMethod::kHalley && sm == rt::SearchMethod::kHalley) w.worst_default = d > w.worst_default ? d : w.worst_default;
      if (!(d <= kFloatVsDouble))
        c.fail("point %ld: set-point %.7g on the target, %.9g in double", points - 1, static_cast<double>(sp), sd.setpoint);
      // For information: the same float code on the host.
      const float hf = key == "q" ? host_float(fam_f2, lm, sm, slip, kappa, rho_e, rho_i, sigma)
                                  : host_float(fam_f, lm, sm, slip, kappa, rho_e, rho_i, sigma);
      if (hf == hf) {
        const double dh = std::fabs(static_cast<double>(sp) - static_cast<double>(hf));
        w.worst_host_float = dh > w.worst_host_float ? dh : w.worst_host_float;
        w.host_float_identical += hf == sp;
      }
    } else if (key != "end") {
      bad(in.path, in.numbers[i], "unknown line \"" + key + "\"");
    }
  }
  if (steps != host_steps.size()) c.fail("the target ran %zu steps, the host %zu", steps, host_steps.size());
  if (!counter_ok) c.fail("no counter check in the report");
  for (const Sweep& w : sweeps)
    if (w.points == 0) c.fail("no sweep points of the %s in the report", w.name);

  std::printf("instructions executed on the target (qemu -icount shift=0; not cycles):\n");
  collecting.print("supervisor_step, collecting");
  tracking.print("supervisor_step, tracking, no re-plan");
  rejected.print("supervisor_step, estimate rejected");
  replan.print("supervisor_step with a re-plan");
  sweeps[0].ls_default.print("look-up + set-point (Newton + Newton)");
  sweeps[0].ls_all.print("look-up + set-point (all methods)");
  sweeps[1].ls_default.print("both exponentials: (Newton + Newton)");
  sweeps[1].ls_all.print("both exponentials: (all methods)");
  std::printf("stack reached on the target: control task %u B, look-up + set-point %u B", stack_steps, stack_points);
  if (stack_bound >= 0) std::printf("; static worst case %ld B", stack_bound);
  std::printf("; budget %u B\n", kStackBudget);
  if (stack_steps > kStackBudget || stack_points > kStackBudget) c.fail("stack over the %u B budget", kStackBudget);
  if (stack_bound >= 0 && stack_steps > static_cast<std::uint32_t>(stack_bound))
    c.fail("the measured stack %u B exceeds the static worst case %ld B: the analysis missed a path", stack_steps,
           stack_bound);
  if (stack_bound > static_cast<long>(kStackBudget)) c.fail("static worst-case stack %ld B over budget", stack_bound);
  for (const Sweep& w : sweeps) {
    std::printf("%s: float on the target against double on the host: %ld points, %ld with UPD_CON = 1, %ld set-points; "
                "largest difference %.3g (Newton + Newton: %.3g; allowed %.3g); %ld statuses differ within %.0e of a "
                "threshold; no NaN: %s\n",
                w.name, w.points, w.upd_con, w.setpoints, w.worst, w.worst_default, kFloatVsDouble, w.status_boundary,
                kBoundaryMargin, c.failures == 0 ? "yes" : "see above");
    std::printf("%s: float on the target against float on the host: %ld of %ld set-points bit-identical, largest "
                "difference %.3g\n",
                w.name, w.host_float_identical, w.setpoints, w.worst_host_float);
  }
  std::printf("%s\n", c.failures == 0 ? "PASS" : "FAIL");
  return c.failures == 0 ? 0 : 1;
}

// ---- cycles -------------------------------------------------------------------
int check_cycles(const Input& out, const Input& regions) {
  Checker c;
  // The measured regions of OUT in order: the overhead pair, spin(100), spin(1000), the
  // steps, the points; each count in OUT excludes the overhead. Each gets a class.
  enum Class { kOther, kCollecting, kTracking, kRejected, kReplan, kLookupSetpoint, kBothLookupSetpoint, kClasses };
  const char* const names[kClasses] = {"", "supervisor_step, collecting", "supervisor_step, tracking, no re-plan",
                                       "supervisor_step, estimate rejected", "supervisor_step with a re-plan",
                                       "look-up + set-point (Newton + Newton)", "the same, both exponentials"};
  struct Item {
    Class cls;
    std::uint32_t count;
  };
  std::vector<Item> items;
  std::uint32_t overhead = 0;
  for (std::size_t i = 0; i < out.lines.size(); ++i) {
    const Fields f{out, i};
    const std::string& key = f.f()[0];
    if (key == "counter") {
      f.need(4);
      overhead = f.u(1);
      items.push_back({kOther, 0});
      items.push_back({kOther, f.u(2)});
      items.push_back({kOther, f.u(3)});
    } else if (key == "s") {
      f.need(6);
      const auto e = static_cast<rt::Event>(f.u(2));
      const bool tracking = f.u(3) == static_cast<std::uint32_t>(rt::Phase::kTracking);
      const Class cls = e == rt::Event::kUpdated || e == rt::Event::kUpdateFailed ? kReplan
                        : e == rt::Event::kRejected                                ? kRejected
                        : tracking                                                 ? kTracking
                                                                                   : kCollecting;
      items.push_back({cls, f.u(4)});
    } else if (key == "p" || key == "q") {
      f.need(16);
      const bool default_ok = f.u(3) == 0 && f.u(4) == 0 && f.u(12) == 0;
      items.push_back({!default_ok ? kOther : key == "p" ? kLookupSetpoint : kBothLookupSetpoint, f.u(14)});
    }
  }
  double worst[kClasses] = {}, worst_fast[kClasses] = {}, total_cycles = 0, total_n = 0;
  std::uint32_t worst_n[kClasses] = {};
  long count[kClasses] = {};
  // The worst look-up + set-point's functions: (cycles, calls, name), and the region's
  // first "f" line while it is read.
  struct Share {
    std::uint32_t cycles, calls;
    std::string name;
  };
  std::vector<Share> worst_shares;
  std::size_t region = 0;
  for (std::size_t i = 0; i < regions.lines.size(); ++i) {
    const Fields f{regions, i};
    if (f.f()[0] != "r") continue;
    f.need(4);
    if (region >= items.size()) bad(regions.path, regions.numbers[i], "more regions than the report has");
    const std::uint32_t n = f.u(1) - overhead;
    const double cycles = static_cast<double>(f.u(2));
    const double fast = static_cast<double>(f.u(3));  // the favourable case
    const Item& item = items[region++];
    if (n != item.count) c.fail("region %zu: %u instructions in the trace, %u by the counter", region - 1, n, item.count);
    const Class k = item.cls;
    if (k == kOther) continue;
    ++count[k];
    worst_fast[k] = std::max(worst_fast[k], fast);
    if (k == kReplan || k == kLookupSetpoint) total_cycles += cycles, total_n += f.u(1);
    if (cycles > worst[k]) {
      worst[k] = cycles, worst_n[k] = n;
      if (k != kLookupSetpoint) continue;
      worst_shares.clear();
      for (std::size_t j = i + 1; j < regions.lines.size() && regions.lines[j][0] == "f"; ++j) {
        const Fields g{regions, j};
        g.need(4);
        worst_shares.push_back({g.u(1), g.u(2), g.f()[3]});
      }
    }
  }
  if (region != items.size())
    bad(regions.path, 0, "has " + std::to_string(region) + " regions, the report " + std::to_string(items.size()));
  std::printf("instruction trace: %zu regions, every count equal to the counter's: %s\n", items.size(),
              c.failures == 0 ? "yes" : "NO");
  std::printf("estimated cycles (Cortex-M4F timings, see scripts/firmware-cost); re-plans and look-ups: %.2f cycles per instruction\n",
              total_n > 0 ? total_cycles / total_n : 0.0);
  for (int k = kCollecting; k < kClasses; ++k)
    std::printf("  %-40s %5ld calls: worst %5u instructions, %6.0f cycles = %5.1f us at 168 MHz (favourable case %4.1f us)\n",
                names[k], count[k], worst_n[k], worst[k], worst[k] / kClockHz * 1e6, worst_fast[k] / kClockHz * 1e6);
  // A figure to report against its target, not a pass/fail check (timing is measured,
  // never asserted); the exit status says whether the trace and the counter agreed.
  const double us = worst[kLookupSetpoint] / kClockHz * 1e6;
  std::printf("  look-up + set-point target %.0f us: %s; even at 1 cycle per instruction the worst case would take %.1f us\n",
              kLookupSetpointBudgetUs, us <= kLookupSetpointBudgetUs ? "met" : "NOT met",
              worst_n[kLookupSetpoint] / kClockHz * 1e6);
  std::sort(worst_shares.begin(), worst_shares.end(), [](const Share& a, const Share& b) { return a.cycles > b.cycles; });
  std::printf("  where the worst look-up + set-point's cycles go (function: cycles, calls entered):\n");
  for (const Share& sh : worst_shares) std::printf("    %6u %3u  %s\n", sh.cycles, sh.calls, sh.name.c_str());
  std::printf("%s\n", c.failures == 0 ? "PASS" : "FAIL");
  return c.failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "scenario" && argc == 3) return check_scenario(read_lines(argv[2]));
  if (mode == "tests" && (argc == 3 || argc == 4)) {
    long bound = -1;
    if (argc == 4) {
      const Input b = read_lines(argv[3]);
      const Fields f{b, 0};
      f.need(1);
      bound = static_cast<long>(f.u(0));
    }
    return check_tests(read_lines(argv[2]), bound);
  }
  if (mode == "cycles" && argc == 4) return check_cycles(read_lines(argv[2]), read_lines(argv[3]));
  std::fprintf(stderr,
               "usage: traction_firmware_check scenario OUT\n"
               "       traction_firmware_check tests OUT [STACK_BOUND_FILE]\n"
               "       traction_firmware_check cycles OUT REGIONS\n");
  return 2;
}
