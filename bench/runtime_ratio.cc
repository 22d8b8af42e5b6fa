// Look-up + set-point against the paper's methods, paired: each round times one pass of
// the paper's scan + golden section and one pass of ours over the same operating points,
// in alternating order, so that the load of a shared machine falls on both alike; the
// figure is the per-round ratio (paper / ours) with its spread over the rounds (after 3
// rounds of warm-up; 201 rounds by default, about 0.2 s per line).
//
//   ./build/bench/runtime_ratio [--rounds N] [--only TEXT] [TABLE ...]
//
// --only: just the lines whose label (table, path, type) contains TEXT, e.g. "compiled double".
// TABLE: a header written by `calibrate --out` or a report (calib/calibration_file.hpp);
// without one, the compiled-in table. For each table and for double and float:
//   generic   Family<T> with every term: Newton look-up + Halley's search, against the
//             paper's methods on the same Family;
//   compiled  Family<T, Terms> with the table's held terms compiled out (as the firmware
//             runs it: for a one-exponential table the one-exponential search), against
//             the paper's methods on that Family.
// Operating points: 1024 pseudo-random points (seed 2015) over the family's look-up
// range, rho_e in [0.02, 0.12], rho_i = 0.04, sigma cycling over 0, 0.25, 0.5, 0.75.
// Per query it also prints, from one untimed pass: curve evaluations, exp and log calls
// in double (counted by the linker's --wrap around libm's exp and log, never in the
// runtime), and the accuracy against a reference (the exact look-up, golden section at
// the smallest tolerance, 1e-9): the largest |k - k_ref| and |s - s_ref|.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "traction/calib/calibration_file.hpp"
#include "traction/runtime/generated_calibration.hpp"
#include "traction/runtime/traction.hpp"

namespace rt = traction::runtime;

// Calls of libm's exp and log from this program (the runtime's double paths call them;
// float uses the runtime's own inline exp and log, which are not counted).
extern "C" {
double __real_exp(double);  // NOLINT(bugprone-reserved-identifier)
double __real_log(double);  // NOLINT(bugprone-reserved-identifier)
long g_exp_calls = 0;
long g_log_calls = 0;
double __wrap_exp(double x) {  // NOLINT(bugprone-reserved-identifier)
  ++g_exp_calls;
  return __real_exp(x);
}
double __wrap_log(double x) {  // NOLINT(bugprone-reserved-identifier)
  ++g_log_calls;
  return __real_log(x);
}
}

namespace {

constexpr int kPoints = 1024;
constexpr double kRhoI = 0.04;
constexpr double kSigmas[] = {0.0, 0.25, 0.5, 0.75};

struct Query {
  rt::OperatingPoint<double> point;
  double sigma;
};

std::vector<Query> make_queries(const rt::Family<double>& family) {
  std::mt19937 rng(2015);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double s_lo = family.min_slip() * 1.01, s_hi = family.slip_max();
  std::vector<Query> out;
  for (int i = 0; i < kPoints; ++i) {
    const double k = 1.0 + (family.size() - 1) * u(rng);
    const double s = s_lo + (s_hi - s_lo) * u(rng);
    const double rho_e = 0.02 + 0.1 * u(rng);
    out.push_back({{s, family.kappa_prime(k, s) - rho_e, rho_e}, kSigmas[i % 4]});
  }
  return out;
}

template <typename T>
struct Answer {
  rt::Status status;
  T index;
  T setpoint;
  int evaluations;
};

// One look-up + set-point, the supervisor's sequence on a soil change.
template <typename T, unsigned Terms>
Answer<T> solve(const rt::Family<T, Terms>& family, const rt::OperatingPoint<T>& p, T sigma, rt::LookupMethod lm,
                rt::SearchMethod sm, T tolerance) {
  const auto found = rt::lookup_curve(family, p, lm);
  if (!found.upd_con()) return {found.status, T(0), T(0), found.evaluations};
  rt::SetpointOptions<T> opt;
  opt.method = sm;
  opt.tolerance = tolerance;
  const auto sp = rt::optimal_setpoint<T, Terms>({found.params, p.rho_e, T(kRhoI), sigma, family.slip_max()}, opt);
  return {sp.status, found.index, sp.setpoint, found.evaluations + sp.evaluations};
}

struct Method {
  const char* name;
  rt::LookupMethod lookup;
  rt::SearchMethod search;
};
constexpr Method kPaper{"paper", rt::LookupMethod::kScan, rt::SearchMethod::kGoldenSection};
constexpr Method kOurs{"ours", rt::LookupMethod::kHalley, rt::SearchMethod::kHalley};

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double at = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(at);
  const double f = at - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] + f * (v[i + 1] - v[i]) : v[i];
}

volatile double g_sink = 0.0;

// One timed pass over every query: nanoseconds per query.
template <typename T, unsigned Terms>
double timed_pass(const rt::Family<T, Terms>& family, const std::vector<rt::OperatingPoint<T>>& points,
                  const std::vector<T>& sigmas, const Method& m) {
  const auto t0 = std::chrono::steady_clock::now();
  T acc = T(0);
  for (std::size_t i = 0; i < points.size(); ++i)
    acc += solve(family, points[i], sigmas[i], m.lookup, m.search, rt::default_setpoint_tolerance<T>()).setpoint;
  const auto t1 = std::chrono::steady_clock::now();
  g_sink = g_sink + static_cast<double>(acc);
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(points.size());
}

std::string g_only;

template <typename T, unsigned Terms>
void compare(const char* title, const rt::Calibration<double>& cal, const std::vector<Query>& queries, int rounds) {
  const std::string full = std::string(title) + (sizeof(T) == sizeof(double) ? " double" : " float");
  if (full.find(g_only) == std::string::npos) return;
  const char* label = title;
  const auto family = rt::Family<T, Terms>::make(cal.cast<T>());
  const auto reference = rt::Family<double>::make(cal);
  if (!family.ok() || !reference.ok()) {
    std::fprintf(stderr, "runtime_ratio: %s: the family is refused (%s)\n", label, rt::status_name(family.status()));
    std::exit(1);
  }
  std::vector<rt::OperatingPoint<T>> points;
  std::vector<T> sigmas;
  for (const Query& q : queries) {
    points.push_back({static_cast<T>(q.point.slip), static_cast<T>(q.point.kappa), static_cast<T>(q.point.rho_e)});
    sigmas.push_back(static_cast<T>(q.sigma));
  }
  // Untimed: evaluations, exp and log calls, accuracy against the reference.
  struct Counts {
    double evaluations = 0, exps = 0, logs = 0, dk = 0, ds = 0;
    int answered = 0;
  };
  const auto count = [&](const Method& m) {
    Counts c;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const long e0 = g_exp_calls, l0 = g_log_calls;
      const Answer<T> a = solve(family, points[i], sigmas[i], m.lookup, m.search, rt::default_setpoint_tolerance<T>());
      c.exps += static_cast<double>(g_exp_calls - e0);
      c.logs += static_cast<double>(g_log_calls - l0);
      c.evaluations += a.evaluations;
      const Answer<double> r = solve(reference, queries[i].point, queries[i].sigma, rt::LookupMethod::kHalley,
                                     rt::SearchMethod::kGoldenSection, rt::min_setpoint_tolerance<double>());
      if (a.status != r.status) {
        std::fprintf(stderr, "runtime_ratio: %s %s: query %zu: status %s, reference %s\n", label, m.name, i,
                     rt::status_name(a.status), rt::status_name(r.status));
        continue;
      }
      if (a.status != rt::Status::kOk) continue;
      ++c.answered;
      c.dk = std::max(c.dk, std::abs(static_cast<double>(a.index) - r.index));
      c.ds = std::max(c.ds, std::abs(static_cast<double>(a.setpoint) - r.setpoint));
    }
    const double n = static_cast<double>(points.size());
    c.evaluations /= n;
    c.exps /= n;
    c.logs /= n;
    return c;
  };
  const Counts paper = count(kPaper), ours = count(kOurs);

  std::vector<double> t_paper, t_ours, ratio;
  for (int r = 0; r < 3; ++r) timed_pass(family, points, sigmas, kPaper), timed_pass(family, points, sigmas, kOurs);
  for (int r = 0; r < rounds; ++r) {
    double tp = 0, to = 0;
    if (r % 2 == 0) {
      tp = timed_pass(family, points, sigmas, kPaper);
      to = timed_pass(family, points, sigmas, kOurs);
    } else {
      to = timed_pass(family, points, sigmas, kOurs);
      tp = timed_pass(family, points, sigmas, kPaper);
    }
    t_paper.push_back(tp);
    t_ours.push_back(to);
    ratio.push_back(tp / to);
  }
  std::printf("%-26s %-6s paper %6.0f ns  ours %6.0f ns  ratio %5.2f (quartiles %5.2f %5.2f, range %5.2f %5.2f)\n",
              label, sizeof(T) == sizeof(double) ? "double" : "float", quantile(t_paper, 0.5), quantile(t_ours, 0.5),
              quantile(ratio, 0.5), quantile(ratio, 0.25), quantile(ratio, 0.75), quantile(ratio, 0.0),
              quantile(ratio, 1.0));
  const auto line = [&](const char* name, const Counts& c) {
    std::printf("%-26s %-6s   %-5s per query: %5.2f evaluations", "", "", name, c.evaluations);
    if (sizeof(T) == sizeof(double)) std::printf(", %5.2f exp, %4.2f log", c.exps, c.logs);
    std::printf("; %d answered, max |k - k_ref| %.1e, max |s - s_ref| %.1e\n", c.answered, c.dk, c.ds);
  };
  line("paper", paper);
  line("ours", ours);
}

// The table's held terms, as generated_terms() finds them for the compiled-in one.
unsigned terms_of(const rt::Calibration<double>& cal) {
  const auto zero = [&](int i) { return cal.sub[i][0] == 0.0 && cal.sub[i][1] == 0.0 && cal.sub[i][2] == 0.0; };
  return (zero(rt::kC1) && zero(rt::kB1) ? 0u : unsigned{rt::kTermSecondExp}) |
         (zero(rt::kD) ? 0u : unsigned{rt::kTermLinear});
}

template <typename T>
void compare_table(const std::string& name, const rt::Calibration<double>& cal, int rounds) {
  const auto reference = rt::Family<double>::make(cal);
  const std::vector<Query> queries = make_queries(reference);
  compare<T, rt::kAllTerms>((name + " generic").c_str(), cal, queries, rounds);
  const std::string compiled = name + " compiled";
  switch (terms_of(cal)) {
    case 0u: compare<T, 0u>(compiled.c_str(), cal, queries, rounds); break;
    case rt::kTermLinear: compare<T, rt::kTermLinear>(compiled.c_str(), cal, queries, rounds); break;
    case rt::kTermSecondExp: compare<T, rt::kTermSecondExp>(compiled.c_str(), cal, queries, rounds); break;
    default: break;  // every term: the generic line is the compiled one
  }
}

}  // namespace

int main(int argc, char** argv) {
  int rounds = 201;
  std::vector<std::string> tables;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--rounds") == 0 && i + 1 < argc) {
      rounds = std::atoi(argv[++i]);
      if (rounds < 1 || rounds > 100000) {
        std::fprintf(stderr, "runtime_ratio: --rounds must be in [1, 100000]\n");
        return 2;
      }
    } else if (std::strcmp(argv[i], "--only") == 0 && i + 1 < argc) {
      g_only = argv[++i];
    } else if (argv[i][0] == '-') {
      std::fprintf(stderr, "usage: runtime_ratio [--rounds N] [--only TEXT] [TABLE ...]\n");
      return 2;
    } else {
      tables.emplace_back(argv[i]);
    }
  }
  std::vector<std::pair<std::string, rt::Calibration<double>>> cals;
  if (tables.empty()) cals.emplace_back(rt::model_name(rt::generated_model()), rt::generated_calibration<double>());
  for (const std::string& t : tables) {
    try {
      const traction::calib::CalibrationFile f = traction::calib::read_calibration_file(t);
      cals.emplace_back(rt::model_name(f.model), f.calibration);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "runtime_ratio: %s\n", e.what());
      return 1;
    }
  }
  for (const auto& [name, cal] : cals) {
    compare_table<double>(name, cal, rounds);
    compare_table<float>(name, cal, rounds);
  }
  return 0;
}
