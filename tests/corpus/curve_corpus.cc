#include "curve_corpus.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <stdexcept>

#include "traction/calib/brixius.hpp"

namespace traction::corpus {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kShearLength = 0.5;  // L of Janosi-Hanamoto, m
constexpr double kOrderCheckMax = 0.6;
constexpr int kCheckSlips = 600;
// A crossing set's crossing: beyond kCrossingMargin plus kCrossingNoiseFactor times the
// sd of the noise and the rounding on each side, at this many points of the two curves.
constexpr double kCrossingMargin = 0.02;
constexpr double kCrossingNoiseFactor = 3.0;
constexpr int kCrossingEvidencePoints = 3;

// Parameters of a model as a function of soil strength t: each component moves from
// `weak` to `strong` (geometrically where `geometric`), and each raises kappa'(s > 0).
struct Ladder {
  SourceModel model;
  std::array<double, 4> weak{}, strong{};
  std::array<bool, 4> geometric{};
  int count = 0;  // parameters in use

  std::array<double, 4> at(double t) const {
    std::array<double, 4> p{};
    for (int i = 0; i < count; ++i) {
      p[i] = geometric[i] ? weak[i] * std::pow(strong[i] / weak[i], t) : weak[i] + (strong[i] - weak[i]) * t;
    }
    return p;
  }
};

// End points drawn per set; `free_draw` draws one curve's parameters from the model's
// whole box, independently per component (used for crossing curves).
Ladder draw_ladder(SourceModel m, Random& r) {
  Ladder l{m};
  switch (m) {
    case SourceModel::kBrixius:
      l.count = 1;
      l.weak = {r.uniform(6.0, 15.0)};
      l.strong = {r.uniform(40.0, 90.0)};
      l.geometric = {true};
      break;
    case SourceModel::kWismerLuth:
      l.count = 1;
      l.weak = {r.uniform(5.0, 12.0)};
      l.strong = {r.uniform(25.0, 60.0)};
      l.geometric = {true};
      break;
    case SourceModel::kJanosiHanamoto:
      // K falls with strength (a firmer soil shears over a shorter distance), so its
      // "weak" end is the larger K.
      l.count = 2;
      l.weak = {r.uniform(0.35, 0.55), r.uniform(0.03, 0.05)};
      l.strong = {r.uniform(0.65, 0.9), r.uniform(0.01, 0.025)};
      l.geometric = {false, true};
      break;
    case SourceModel::kTwoExponential: {
      l.count = 4;
      const double c1w = r.uniform(0.0, 0.1);
      l.weak = {r.uniform(0.15, 0.35), r.uniform(4.0, 10.0), c1w, r.uniform(0.2, 1.0)};
      l.strong = {r.uniform(0.4, 0.7), r.uniform(10.0, 40.0), r.uniform(c1w, 0.35), r.uniform(1.0, 4.0)};
      l.geometric = {false, true, false, true};
      break;
    }
    case SourceModel::kSchreiberKutzbach: {
      l.count = 3;
      const bool falling = r.chance(0.6);
      const double dw = falling ? r.uniform(-0.3, -0.1) : r.uniform(0.0, 0.05);
      const double ds = falling ? r.uniform(dw, 0.0) : r.uniform(dw, 0.15);
      l.weak = {r.uniform(0.3, 0.45), r.uniform(4.0, 10.0), dw};
      l.strong = {r.uniform(0.55, 0.8), r.uniform(10.0, 30.0), ds};
      l.geometric = {false, true, false};
      break;
    }
  }
  return l;
}

// End points of a set whose curves crowd at s = 0.5 (GeneratedSet::close_neighbours):
// Wismer-Luth with large C_n, or one exponential with a plateau common to the set.
Ladder draw_close_ladder(SourceModel m, Random& r) {
  Ladder l{m};
  if (m == SourceModel::kWismerLuth) {
    l.count = 1;
    l.weak = {r.uniform(15.0, 30.0)};
    l.strong = {r.uniform(45.0, 90.0)};
    l.geometric = {true};
  } else {
    l.count = 4;
    const double plateau = r.uniform(0.55, 0.8);
    l.weak = {plateau, r.uniform(4.0, 8.0), 0.0, 0.0};
    l.strong = {plateau, r.uniform(25.0, 45.0), 0.0, 0.0};
    l.geometric = {false, true, false, false};
  }
  return l;
}

std::array<double, 4> free_draw(SourceModel m, Random& r) {
  switch (m) {
    case SourceModel::kJanosiHanamoto: return {r.uniform(0.35, 0.9), r.uniform(0.01, 0.05)};
    case SourceModel::kTwoExponential:
      return {r.uniform(0.15, 0.7), r.uniform(4.0, 40.0), r.uniform(0.0, 0.35), r.uniform(0.2, 4.0)};
    case SourceModel::kSchreiberKutzbach: return {r.uniform(0.3, 0.8), r.uniform(4.0, 30.0), r.uniform(-0.3, 0.15)};
    default: return draw_ladder(m, r).at(r.uniform());
  }
}

double rho_e_of(SourceModel m, const std::array<double, 4>& p, double t) {
  if (m == SourceModel::kBrixius) return calib::brixius_rho_e(p[0]);
  if (m == SourceModel::kWismerLuth) return std::clamp(1.2 / p[0], 0.03, 0.15);
  return 0.15 - 0.12 * t;
}

std::string label_of(SourceModel m, const std::array<double, 4>& p, int style, int number) {
  if (style == 1) return fmt::format("soil {}", number + 1);
  if (style == 2) return std::string(1, static_cast<char>('A' + number));
  switch (m) {
    case SourceModel::kBrixius: return fmt::format("Bn={:.3g}", p[0]);
    case SourceModel::kWismerLuth: return fmt::format("Cn={:.3g}", p[0]);
    case SourceModel::kJanosiHanamoto: return fmt::format("K={:.4f}/k={:.3f}", p[1], p[0]);
    default: return fmt::format("c{}", number + 1);
  }
}

Degradation draw_degradation(Random& r) {
  Degradation d;
  const int pick = r.integer(0, 3);
  d.decimals = pick == 0 ? 0 : pick + 1;  // full, 2, 3 or 4
  d.noise_sd = r.chance(0.4) ? 0.0 : r.uniform(0.002, 0.005);
  d.digitised = r.chance(0.15);
  if (d.digitised) d.decimals = r.integer(2, 3);
  d.rows_interleaved = r.chance(0.25);
  d.rows_shuffled = !d.rows_interleaved && r.chance(0.3);
  return d;
}

// The number as written into the file, and the double the reader makes of it.
struct Cell {
  std::string text;
  double value;
};
Cell cell(double v, int decimals) {
  std::string t = decimals > 0 ? fmt::format("{:.{}f}", v, decimals) : fmt::format("{}", v);
  if (t == "-0" || t.find_first_not_of("-0.") == std::string::npos) t = decimals > 0 ? fmt::format("{:.{}f}", 0.0, decimals) : "0";
  return {t, std::strtod(t.c_str(), nullptr)};
}

struct Points {
  std::vector<Cell> slip, kappa_prime;
};

// 12..40 irregular slips and the degraded values of `curve` at them, ascending.
Points sample_curve(const TrueCurve& curve, const Degradation& d, Random& r) {
  const int n = r.integer(12, 40);
  const double lo = r.chance(0.7) ? 0.0 : r.uniform(0.005, 0.05);
  const double pick = r.uniform();
  const double hi = pick < 0.5 ? 0.5 : pick < 0.75 ? r.uniform(0.5, 0.6) : r.uniform(0.4, 0.5);
  // Gaps between 0.3 and 1.3 times a unit: irregular, but never closer than the
  // rounding of the slips.
  std::vector<double> gaps(n - 1);
  for (double& g : gaps) g = 0.3 + r.uniform();
  const double total = std::accumulate(gaps.begin(), gaps.end(), 0.0);
  const int slip_decimals = d.digitised ? 3 : d.decimals > 0 ? std::max(d.decimals, 3) : 0;
  Points pts;
  double s = lo;
  for (int j = 0; j < n; ++j) {
    if (j > 0) s += (hi - lo) * gaps[j - 1] / total;
    const double s_true = j == n - 1 ? hi : s;
    double s_read = s_true;
    if (d.digitised && s_true > 0.0) s_read = std::max(0.0, s_true + 0.002 * r.normal());
    const Cell sc = cell(s_read, slip_decimals);
    const double noise = d.noise_sd > 0.0 ? d.noise_sd * r.normal() : 0.0;
    const Cell kc = cell(curve(s_true) + noise, d.decimals);
    // A digitised slip can repeat or step back after rounding: keep the slips distinct.
    if (!pts.slip.empty() && sc.value <= pts.slip.back().value) continue;
    pts.slip.push_back(sc);
    pts.kappa_prime.push_back(kc);
  }
  return pts;
}

template <typename T>
void shuffle(std::vector<T>& v, Random& r) {
  for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[static_cast<std::size_t>(r.integer(0, static_cast<int>(i) - 1))]);
}

// True curves of an ordered set of m soils: levels at s = 0.5 drawn at random gaps in
// the ladder's range, with no minimum spacing (neighbours may be closer than the noise),
// or an empty vector when the ladder's range is empty.
std::vector<std::array<double, 4>> ordered_params(const Ladder& l, int m, Random& r, std::vector<double>& strengths) {
  const auto level = [&l](double t) { return true_kappa_prime(l.model, l.at(t), 0.5); };
  const double l0 = level(0.0), l1 = level(1.0);
  const double free = l1 - l0;
  if (!(free > 0.0)) return {};
  std::vector<double> w(m + 1);
  for (double& x : w) x = r.uniform();
  const double used = free * r.uniform(0.5, 1.0) / std::accumulate(w.begin(), w.end(), 0.0);
  std::vector<std::array<double, 4>> out;
  strengths.clear();
  double target = l0 + w[0] * used;
  for (int j = 0; j < m; ++j) {
    if (j > 0) target += w[j] * used;
    double a = 0.0, b = 1.0;  // bisection: level is increasing in t
    for (int it = 0; it < 80; ++it) {
      const double mid = 0.5 * (a + b);
      (level(mid) < target ? a : b) = mid;
    }
    strengths.push_back(0.5 * (a + b));
    out.push_back(l.at(strengths.back()));
  }
  return out;
}

// Whether true curves a and b, sampled at pa and pb, cross where both have data (in
// [0.03, 0.5]) by more than `margin` on each side, each side at kCrossingEvidencePoints
// points of the two curves at least.
bool crosses_in_data(const TrueCurve& a, const Points& pa, const TrueCurve& b, const Points& pb, double margin) {
  const double lo = std::max({0.03, pa.slip.front().value, pb.slip.front().value});
  const double hi = std::min({0.5, pa.slip.back().value, pb.slip.back().value});
  int above = 0, below = 0;
  for (const Points* p : {&pa, &pb})
    for (const Cell& c : p->slip) {
      if (c.value < lo || c.value > hi) continue;
      const double d = b(c.value) - a(c.value);
      above += d > margin;
      below += d < -margin;
    }
  return above >= kCrossingEvidencePoints && below >= kCrossingEvidencePoints;
}

bool strictly_ordered(const std::vector<TrueCurve>& curves) {
  for (std::size_t j = 1; j < curves.size(); ++j)
    for (int i = 1; i <= kCheckSlips; ++i) {
      const double s = kOrderCheckMax * i / kCheckSlips;
      if (!(curves[j](s) > curves[j - 1](s))) return false;
    }
  return true;
}

std::string model_key(SourceModel m) {
  switch (m) {
    case SourceModel::kBrixius: return "brixius";
    case SourceModel::kWismerLuth: return "wismer_luth";
    case SourceModel::kJanosiHanamoto: return "janosi_hanamoto";
    case SourceModel::kTwoExponential: return "two_exponential";
    case SourceModel::kSchreiberKutzbach: return "schreiber_kutzbach";
  }
  return "?";
}

}  // namespace

const char* to_string(SourceModel m) noexcept {
  switch (m) {
    case SourceModel::kBrixius: return "Brixius";
    case SourceModel::kWismerLuth: return "Wismer-Luth";
    case SourceModel::kJanosiHanamoto: return "Janosi-Hanamoto";
    case SourceModel::kTwoExponential: return "two-exponential";
    case SourceModel::kSchreiberKutzbach: return "Schreiber-Kutzbach";
  }
  return "?";
}

const char* to_string(Expect e) noexcept {
  switch (e) {
    case Expect::kCalibrate: return "calibrate";
    case Expect::kCrossing: return "refuse:crossing";
    case Expect::kCopy: return "refuse:copy";
    case Expect::kNearCopy: return "refuse:near-copy";
  }
  return "?";
}

std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

double Random::uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
double Random::uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
int Random::integer(int lo, int hi) {
  return std::min(hi, lo + static_cast<int>(std::floor(uniform() * (hi - lo + 1))));
}
double Random::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  const double u1 = 1.0 - uniform();  // (0, 1]
  const double u2 = uniform();
  const double rad = std::sqrt(-2.0 * std::log(u1));
  spare_ = rad * std::sin(2.0 * kPi * u2);
  has_spare_ = true;
  return rad * std::cos(2.0 * kPi * u2);
}

double true_kappa_prime(SourceModel m, const std::array<double, 4>& p, double s) noexcept {
  switch (m) {
    case SourceModel::kBrixius: return calib::brixius_kappa_prime(p[0], s);
    case SourceModel::kWismerLuth: return 0.75 * (1.0 - std::exp(-0.3 * p[0] * s));
    case SourceModel::kJanosiHanamoto: {
      const double x = s * kShearLength / p[1];
      // (1 - e^-x)/x -> 1 as x -> 0: kappa'(0) = 0; expm1 keeps it exact for small x.
      return x == 0.0 ? 0.0 : p[0] * (1.0 + std::expm1(-x) / x);
    }
    case SourceModel::kTwoExponential: return -p[0] * std::expm1(-p[1] * s) - p[2] * std::expm1(-p[3] * s);
    case SourceModel::kSchreiberKutzbach: return -p[0] * std::expm1(-p[1] * s) + p[2] * s;
  }
  return 0.0;
}

double TrueCurve::operator()(double s) const noexcept { return true_kappa_prime(model, p, s); }

std::string TrueCurve::describe() const {
  switch (model) {
    case SourceModel::kBrixius: return fmt::format("Brixius B_n={:.4g}", p[0]);
    case SourceModel::kWismerLuth: return fmt::format("Wismer-Luth C_n={:.4g}", p[0]);
    case SourceModel::kJanosiHanamoto: return fmt::format("Janosi-Hanamoto k_max={:.4g} K={:.4g}", p[0], p[1]);
    case SourceModel::kTwoExponential:
      return fmt::format("two-exponential c0={:.4g} b0={:.4g} c1={:.4g} b1={:.4g}", p[0], p[1], p[2], p[3]);
    case SourceModel::kSchreiberKutzbach:
      return fmt::format("Schreiber-Kutzbach a={:.4g} c={:.4g} d={:.4g}", p[0], p[1], p[2]);
  }
  return "?";
}

std::string Degradation::describe() const {
  std::string out = decimals > 0 ? fmt::format("{} decimals", decimals) : "full precision";
  if (noise_sd > 0.0) out += fmt::format(", noise sd {:.4f}", noise_sd);
  if (digitised) out += ", digitised";
  if (rows_interleaved) out += ", rows interleaved";
  if (rows_shuffled) out += ", rows shuffled";
  return out;
}

std::string GeneratedSet::name() const { return fmt::format("set{:03d}-{}.csv", index, model_key(model)); }

std::string GeneratedSet::describe() const {
  std::string out = fmt::format("{} ({} curves{}, {}; {})", name(), set.curves.size(),
                                close_neighbours ? ", close neighbours" : "", degradation.describe(), to_string(expect));
  if (!why.empty()) out += ": " + why;
  return out;
}

std::string GeneratedCurve::describe() const {
  return fmt::format("{} ({} points, s {:.3f}..{:.3f}, {})", truth.describe(), slip.size(), slip.front(), slip.back(),
                     degradation.describe());
}

std::vector<Crossing> find_crossings(const std::vector<TrueCurve>& curves, double s_lo, double s_hi, double margin) {
  std::vector<Crossing> out;
  for (std::size_t a = 0; a < curves.size(); ++a)
    for (std::size_t b = a + 1; b < curves.size(); ++b) {
      double lo = 0.0, hi = 0.0, first_change = -1.0;
      double first_sign = 0.0;
      for (int i = 0; i <= kCheckSlips; ++i) {
        const double s = s_lo + (s_hi - s_lo) * i / kCheckSlips;
        const double diff = curves[a](s) - curves[b](s);
        lo = std::min(lo, diff);
        hi = std::max(hi, diff);
        const double sign = diff > 0.0 ? 1.0 : diff < 0.0 ? -1.0 : 0.0;
        if (first_sign == 0.0) first_sign = sign;
        else if (first_change < 0.0 && sign != 0.0 && sign != first_sign) first_change = s;
      }
      if (lo < -margin && hi > margin) out.push_back({curves[a].label, curves[b].label, first_change});
    }
  return out;
}

GeneratedSet generate_set(std::uint64_t corpus_seed, int index) {
  GeneratedSet g;
  g.index = index;
  g.seed = splitmix64(corpus_seed + static_cast<std::uint64_t>(index));
  Random r(g.seed);
  static constexpr Expect kRefusals[] = {Expect::kCrossing, Expect::kCopy, Expect::kNearCopy, Expect::kCrossing};
  g.expect = index % 4 == 3 ? kRefusals[(index / 4) % 4] : Expect::kCalibrate;
  if (g.expect == Expect::kCrossing) {
    static constexpr SourceModel kCanCross[] = {SourceModel::kJanosiHanamoto, SourceModel::kTwoExponential,
                                                SourceModel::kSchreiberKutzbach};
    g.model = kCanCross[r.integer(0, 2)];
  } else if (g.expect == Expect::kCalibrate && index % 8 == 6) {
    g.close_neighbours = true;
    g.model = (index / 8) % 2 == 0 ? SourceModel::kWismerLuth : SourceModel::kTwoExponential;
  } else {
    g.model = static_cast<SourceModel>(index % kSourceModelCount);
  }
  g.degradation = draw_degradation(r);
  const bool fixed_rho_i = g.model == SourceModel::kBrixius || g.model == SourceModel::kWismerLuth;
  g.rho_i = fixed_rho_i ? calib::kBrixiusRhoI : r.uniform(0.02, 0.05);
  const int label_style = r.integer(0, 2);

  // The ordered soils.
  std::vector<std::array<double, 4>> params;
  std::vector<double> strengths;
  for (int attempt = 0;; ++attempt) {
    if (attempt == 200) throw std::runtime_error("corpus: no ordered set found for " + g.name());
    const Ladder ladder = g.close_neighbours ? draw_close_ladder(g.model, r) : draw_ladder(g.model, r);
    params = ordered_params(ladder, r.integer(3, 12), r, strengths);
    if (params.empty()) continue;
    g.truth.clear();
    std::vector<int> numbers(params.size());
    std::iota(numbers.begin(), numbers.end(), 0);
    shuffle(numbers, r);  // "soil 3" need not be the third weakest
    for (std::size_t j = 0; j < params.size(); ++j) {
      g.truth.push_back({label_of(g.model, params[j], label_style, numbers[j]), g.model, params[j],
                         rho_e_of(g.model, params[j], strengths[j])});
    }
    bool unique = true;
    for (std::size_t j = 1; j < g.truth.size(); ++j) unique = unique && g.truth[j].label != g.truth[j - 1].label;
    if (unique && strictly_ordered(g.truth)) break;
  }

  std::vector<Points> points;
  for (const TrueCurve& c : g.truth) points.push_back(sample_curve(c, g.degradation, r));

  if (g.expect == Expect::kCrossing) {
    // Replace one soil by one that crosses another clearly inside the slip range.
    for (int attempt = 0;; ++attempt) {
      if (attempt == 5000) throw std::runtime_error("corpus: no crossing curve found for " + g.name());
      const std::size_t j = static_cast<std::size_t>(r.integer(0, static_cast<int>(g.truth.size()) - 1));
      std::vector<TrueCurve> trial = g.truth;
      trial[j].p = free_draw(g.model, r);
      trial[j].rho_e = rho_e_of(g.model, trial[j].p, r.uniform());
      if (label_style == 0 && g.model == SourceModel::kJanosiHanamoto) {
        // Its label names its parameters.
        trial[j].label = label_of(g.model, trial[j].p, 0, 0);
        const auto same = [&](const TrueCurve& c) { return &c != &trial[j] && c.label == trial[j].label; };
        if (std::any_of(trial.begin(), trial.end(), same)) continue;
      }
      std::vector<Points> trial_points = points;
      trial_points[j] = sample_curve(trial[j], g.degradation, r);
      // A crossing the data show: beyond the noise and the rounding on both sides, at
      // kCrossingEvidencePoints points of the two curves each, where both have data.
      const double rounding = g.degradation.decimals > 0 ? std::pow(10.0, -g.degradation.decimals) : 0.0;
      const double margin = kCrossingMargin + kCrossingNoiseFactor * std::hypot(g.degradation.noise_sd, rounding / std::sqrt(12.0));
      bool evident = false;
      for (std::size_t other = 0; other < trial.size() && !evident; ++other)
        if (other != j) evident = crosses_in_data(trial[j], trial_points[j], trial[other], trial_points[other], margin);
      if (!evident) continue;
      g.truth = trial;
      // Every pair whose true curves cross where both have data may be named.
      for (std::size_t a = 0; a < trial.size(); ++a)
        for (std::size_t b = a + 1; b < trial.size(); ++b) {
          const double lo = std::max({0.03, trial_points[a].slip.front().value, trial_points[b].slip.front().value});
          const double hi = std::min({0.5, trial_points[a].slip.back().value, trial_points[b].slip.back().value});
          if (!(hi > lo)) continue;
          for (const Crossing& c : find_crossings({trial[a], trial[b]}, lo, hi, 0.0)) g.crossings.push_back(c);
        }
      points = std::move(trial_points);
      break;
    }
    std::string pairs;
    for (const Crossing& c : g.crossings) {
      pairs += fmt::format("{}'{}' and '{}' at s = {:.3f}", pairs.empty() ? "" : "; ", c.first, c.second, c.slip);
    }
    g.why = "true curves cross: " + pairs;
  } else if (g.expect == Expect::kCopy || g.expect == Expect::kNearCopy) {
    const std::size_t j = static_cast<std::size_t>(r.integer(0, static_cast<int>(g.truth.size()) - 1));
    TrueCurve copy = g.truth[j];
    copy.label = g.truth[j].label + "b";
    Points copied = points[j];
    if (g.expect == Expect::kNearCopy) {
      // Both written in full, so that the 1e-6 is in the file.
      for (std::size_t i = 0; i < copied.kappa_prime.size(); ++i) {
        points[j].kappa_prime[i] = cell(points[j].kappa_prime[i].value, 0);
        copied.kappa_prime[i] = cell(points[j].kappa_prime[i].value + 1e-6, 0);
      }
    }
    g.copy_of = g.truth[j].label;
    g.copy_label = copy.label;
    g.why = fmt::format("'{}' is {} of '{}'", copy.label,
                        g.expect == Expect::kCopy ? "an exact copy" : "a copy (+1e-6)", g.copy_of);
    g.truth.push_back(copy);
    points.push_back(copied);
  }

  // The file: curves in random order, rows possibly shuffled or interleaved.
  std::vector<std::string> rows;
  std::vector<std::size_t> order(g.truth.size());
  std::iota(order.begin(), order.end(), 0);
  shuffle(order, r);
  for (std::size_t c : order) {
    std::vector<std::string> curve_rows;
    for (std::size_t i = 0; i < points[c].slip.size(); ++i) {
      curve_rows.push_back(fmt::format("{},{},{}\n", g.truth[c].label, points[c].slip[i].text, points[c].kappa_prime[i].text));
    }
    if (g.degradation.rows_shuffled) shuffle(curve_rows, r);
    rows.insert(rows.end(), curve_rows.begin(), curve_rows.end());
  }
  if (g.degradation.rows_interleaved) shuffle(rows, r);
  g.csv = fmt::format("# corpus set {} ({}), seed {:#x}\ncurve,slip,kappa_prime\n", index, to_string(g.model), g.seed);
  for (const std::string& row : rows) g.csv += row;
  try {
    g.set = calib::parse_curves_csv(g.csv, g.name());
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("corpus: the reader refuses a generated set: ") + e.what());
  }
  return g;
}

GeneratedCurve generate_curve(std::uint64_t corpus_seed, int index) {
  Random r(splitmix64(corpus_seed ^ (0x5eedULL << 32) ^ static_cast<std::uint64_t>(index)));
  GeneratedCurve g;
  const SourceModel m = static_cast<SourceModel>(index % kSourceModelCount);
  const double t = r.uniform();
  const auto p = r.chance(0.5) ? draw_ladder(m, r).at(t) : free_draw(m, r);
  g.truth = {fmt::format("curve{}", index), m, p, rho_e_of(m, p, t)};
  g.degradation = draw_degradation(r);
  const Points pts = sample_curve(g.truth, g.degradation, r);
  for (std::size_t i = 0; i < pts.slip.size(); ++i) {
    g.slip.push_back(pts.slip[i].value);
    g.kappa_prime.push_back(pts.kappa_prime[i].value);
  }
  return g;
}

}  // namespace traction::corpus
