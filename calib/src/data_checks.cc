#include "pipeline_internal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "traction/runtime/family.hpp"

namespace traction::calib::detail {

namespace {

// Curves whose fits differ by at most this fraction of the largest kappa'50 anywhere on
// the slips both have data at are one curve under two labels.
constexpr double kSameCurveFraction = 1e-4;

// Two curves cross when each lies above the other by more than this many times the
// larger of their fit rmse and of the standard error of their difference (noise_between).
constexpr double kCrossingResiduals = 3.0;

// Each side of a crossing holds at this many points of the two curves at least: one or
// two points beyond the noise are an outlier or a misread slip (a digitised curve's
// steep start), not a crossing.
constexpr int kCrossingPoints = 3;

}  // namespace

double noise_between(const fit::CurveFitSummary& a, const fit::CurveFitSummary& b, double s) {
  double var = 0.0;
  for (const fit::CurveFitSummary* c : {&a, &b}) {
    if (!c->covariance_available) continue;
    const auto d = runtime::curve_jet<runtime::kJetGradient>(c->params, s);
    for (int i = 0; i < runtime::kParamCount; ++i)
      for (int k = 0; k < runtime::kParamCount; ++k)
        if (c->std_error[i] && c->std_error[k])
          var += d.dq[i] * d.dq[k] * c->correlation[i][k] * *c->std_error[i] * *c->std_error[k];
  }
  return kCrossingResiduals * std::max(std::max(a.rmse, b.rmse), std::sqrt(std::max(var, 0.0)));
}

namespace {

std::string where(const CurveResult& c) { return fmt::format("'{}' (line {})", c.label, c.first_line); }

// Theorem 1 needs every curve to end above zero.
void check_ends_above_zero(const CurveSet& set, const CalibrationOptions& o, const CalibrationResult& r) {
  for (const CurveResult& c : r.curves) {
    if (!(c.kappa_at_s1 > 0.0)) {
      throw Refusal(fmt::format("{}: curve {} has kappa'({}) = {:.6g} <= 0: Theorem 1 needs every curve to "
                                "end above zero; check the sign convention (kappa' = kappa + rho_e) or drop it",
                                set.file, where(c), o.s1, c.kappa_at_s1),
                    {c.label}, {o.s1});
    }
  }
}

// Two labels of one curve: fits that differ by at most kSameCurveFraction * top
// everywhere have kappa'50 within that of each other, so only such pairs are compared.
void check_copies(const CurveSet& set, const CalibrationOptions& o, const CalibrationResult& r) {
  double top = 0.0;
  for (const CurveResult& c : r.curves) top = std::max(top, c.kappa_at_s1);
  for (std::size_t a = 0; a < r.curves.size(); ++a) {
    for (std::size_t b = a + 1; b < r.curves.size(); ++b) {
      if (std::fabs(r.curves[b].kappa_at_s1 - r.curves[a].kappa_at_s1) > kSameCurveFraction * top) continue;
      const ReferenceCurve& da = set.curve(r.curves[a].label);
      const ReferenceCurve& db = set.curve(r.curves[b].label);
      const double s_lo = std::max(da.slip.front(), db.slip.front());
      const double s_hi = std::min({o.s1, da.slip.back(), db.slip.back()});
      if (!(s_hi > s_lo)) continue;
      double gap = 0.0, at_s = 0.0;
      for (int g = 0; g <= kGrid; ++g) {
        const double s = s_lo + (s_hi - s_lo) * g / kGrid;
        const double d = std::fabs(runtime::kappa_prime(r.curves[a].fit.params, s) -
                                   runtime::kappa_prime(r.curves[b].fit.params, s));
        if (d > gap) gap = d, at_s = s;
      }
      if (gap <= kSameCurveFraction * top) {
        const CurveResult& first = r.curves[a].first_line < r.curves[b].first_line ? r.curves[a] : r.curves[b];
        const CurveResult& second = &first == &r.curves[a] ? r.curves[b] : r.curves[a];
        throw Refusal(fmt::format("{}: curves {} and {} hold the same curve (their fits differ by at most {:.2g}, at "
                                  "slip {:.3f}): a family needs distinct soils; remove one of them",
                                  set.file, where(first), where(second), gap, at_s),
                      {first.label, second.label}, {at_s});
      }
    }
  }
}

// The difference b - a of two curves' shapes on a grid of the slips both have data at
// (a fit says nothing about crossings outside it), with their noise, and of the second
// opinion: the one-exponential fits (a step or a straight-line term of a two-exponential
// fit can bend its end away from the data's trend, and it can overshoot in a gap of the
// data); a curve whose shape needs the linear term is judged by the linear model with
// one exponential. No second opinion where a curve has none.
struct PairProfile {
  const ReferenceCurve* da = nullptr;
  const ReferenceCurve* db = nullptr;
  double s_lo = 0.0, s_hi = 0.0;
  bool simple = false;
  std::vector<double> slip, diff, noise, simple_diff;
};

PairProfile pair_profile(const ReferenceCurve& da, const ReferenceCurve& db, const CalibrationOptions& o,
                         const CurveResult& a, const CurveResult& b) {
  PairProfile p;
  p.da = &da;
  p.db = &db;
  p.s_lo = std::max(p.da->slip.front(), p.db->slip.front());
  p.s_hi = std::min({o.s1, p.da->slip.back(), p.db->slip.back()});
  if (!(p.s_hi > p.s_lo)) return p;
  const auto opinion = [&](const CurveResult& c) -> const fit::CurveFitSummary& {
    const bool needs_line = o.model == runtime::CurveModel::kTwoExponential && c.shape.params.d != 0.0;
    return needs_line ? c.shape_one_exponential : c.one_exponential;
  };
  p.simple = opinion(a).usable() && opinion(b).usable();
  p.slip.resize(kGrid + 1), p.diff.resize(kGrid + 1), p.noise.resize(kGrid + 1), p.simple_diff.resize(kGrid + 1);
  for (int g = 0; g <= kGrid; ++g) {
    const double s = p.s_lo + (p.s_hi - p.s_lo) * g / kGrid;
    p.slip[g] = s;
    p.diff[g] = runtime::kappa_prime(b.shape.params, s) - runtime::kappa_prime(a.shape.params, s);
    p.noise[g] = noise_between(a.shape, b.shape, s);
    if (p.simple) p.simple_diff[g] = runtime::kappa_prime(opinion(b).params, s) - runtime::kappa_prime(opinion(a).params, s);
  }
  return p;
}

// Whether b - a exceeds the noise on the side `sign` (+1: b above a), at enough points of
// the two curves to be more than an outlier, and in the second opinion too; its largest
// excess into amount, at_s, at_noise.
bool side_holds(const PairProfile& p, double sign, double& amount, double& at_s, double& at_noise) {
  const auto excess = [&](int g) { return sign * p.diff[g] - p.noise[g]; };
  int best = -1;
  for (int g = 0; g <= kGrid; ++g)
    if (excess(g) > 0.0 && (best < 0 || excess(g) > excess(best))) best = g;
  if (best < 0) return false;
  amount = sign * p.diff[best], at_s = p.slip[best], at_noise = p.noise[best];
  int first = best, last = best;
  while (first > 0 && excess(first - 1) > 0.0) --first;
  while (last < kGrid && excess(last + 1) > 0.0) ++last;
  const double half = 0.5 * (p.s_hi - p.s_lo) / kGrid;
  int points = 0;
  for (const ReferenceCurve* d : {p.da, p.db})
    for (double s : d->slip) points += s >= p.slip[first] - half && s <= p.slip[last] + half;
  if (points < kCrossingPoints) return false;
  if (!p.simple) return true;
  for (int g = 0; g <= kGrid; ++g)
    if (sign * p.simple_diff[g] - p.noise[g] > 0.0) return true;
  return false;
}

// Bounds on every curve's shape fit between the nodes of one slip grid over all the
// curves' data, which show most pairs not to cross without their profile: on a cell of
// width h a function lies within h^2/8 max|f''| of the chord between its ends, and
// kappa''(s) = -c0 b0^2 e^(-b0 s) - c1 b1^2 e^(-b1 s) has each term monotone in s.
class ShapeBounds {
 public:
  static constexpr int kCells = 256;

  ShapeBounds(const std::vector<const ReferenceCurve*>& data, const CalibrationOptions& o, const CalibrationResult& r) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const ReferenceCurve* d : data) lo = std::min(lo, d->slip.front()), hi = std::max(hi, d->slip.back());
    hi = std::min(hi, o.s1);
    s0_ = lo;
    h_ = (hi - lo) / kCells;
    if (!(h_ > 0.0) || !std::isfinite(h_)) return;  // no pair has a common slip range
    const std::size_t n = r.curves.size();
    value_.resize(n * (kCells + 1));
    bend_.resize(n * kCells);
    std::array<double, kCells + 1> node{};
    for (int k = 0; k <= kCells; ++k) node[k] = s0_ + h_ * k;
    for (std::size_t c = 0; c < n; ++c) {
      const fit::Params& q = r.curves[c].shape.params;
      // Far above the rounding of the values and of the pairs' slips (a few ulps of
      // terms of order |q|), far below any noise.
      const double margin = 1e-9 * (1.0 + std::fabs(q.a0) + std::fabs(q.c0) + std::fabs(q.c1) + std::fabs(q.d));
      for (int k = 0; k <= kCells; ++k) value_[c * (kCells + 1) + k] = runtime::kappa_prime(q, node[k]);
      const auto curvature = [](double amp, double rate, double s) { return std::fabs(amp) * rate * rate * std::exp(-rate * s); };
      for (int k = 0; k < kCells; ++k) {
        double m = 0.0;
        for (const auto& [amp, rate] : {std::pair{q.c0, q.b0}, std::pair{q.c1, q.b1}})
          m += std::max(curvature(amp, rate, node[k]), curvature(amp, rate, node[k + 1]));
        bend_[c * kCells + k] = (1.0 + 1e-6) * m * h_ * h_ / 8.0 + margin;
      }
    }
  }

  // Whether b - a may exceed `threshold` on [s_lo, s_hi] both above and below (false only
  // where the bounds show one side cannot; NaN anywhere cannot be shown).
  bool may_cross(std::size_t a, std::size_t b, double s_lo, double s_hi, double threshold) const {
    if (value_.empty()) return true;
    // The cells around the range's ends too: a pair's grid slips round past them.
    const auto cell = [&](double s) { return static_cast<int>(std::floor((s - s0_) / h_)); };
    const int first = std::max(0, cell(s_lo) - 1), last = std::min(kCells - 1, cell(s_hi) + 1);
    const double* va = &value_[a * (kCells + 1)];
    const double* vb = &value_[b * (kCells + 1)];
    const double* ea = &bend_[a * kCells];
    const double* eb = &bend_[b * kCells];
    bool above = false, below = false;
    for (int k = first; k <= last; ++k) {
      const double d0 = vb[k] - va[k], d1 = vb[k + 1] - va[k + 1], slack = ea[k] + eb[k];
      above = above || !(std::max(d0, d1) + slack <= threshold);
      below = below || !(std::max(-d0, -d1) + slack <= threshold);
      if (above && below) return true;
    }
    return false;
  }

 private:
  double s0_ = 0.0, h_ = 0.0;
  std::vector<double> value_;  // curve c's kappa' at node k: [c * (kCells + 1) + k]
  std::vector<double> bend_;   // the chord's bound on cell k: [c * kCells + k]
};

}  // namespace

// Every pair (a below b in level order) that crosses wherever both have data: soils are
// ordered at every slip, also below where the runtime's look-up starts (near zero slip
// the noise keeps them apart). A side needs b - a beyond the noise, which is at least
// kCrossingResiduals times the larger rmse, so a pair bounded within that on one side is
// skipped.
std::vector<CrossingPair> find_crossings(const CurveSet& set, const CalibrationOptions& o, const CalibrationResult& r,
                                         bool all_pairs) {
  std::vector<const ReferenceCurve*> data;
  for (const CurveResult& c : r.curves) data.push_back(&set.curve(c.label));
  const ShapeBounds bounds(data, o, r);
  std::vector<CrossingPair> crossings;
  for (std::size_t i = 0; i < r.curves.size(); ++i)
    for (std::size_t j = i + 1; j < r.curves.size(); ++j) {
      const CurveResult &a = r.curves[i], &b = r.curves[j];
      const double s_lo = std::max(data[i]->slip.front(), data[j]->slip.front());
      const double s_hi = std::min({o.s1, data[i]->slip.back(), data[j]->slip.back()});
      if (!(s_hi > s_lo)) continue;
      if (!all_pairs && !bounds.may_cross(i, j, s_lo, s_hi, kCrossingResiduals * std::max(a.shape.rmse, b.shape.rmse)))
        continue;
      const PairProfile prof = pair_profile(*data[i], *data[j], o, a, b);
      CrossingPair p{&a, &b};
      if (side_holds(prof, -1.0, p.below, p.below_s, p.below_noise) &&
          side_holds(prof, 1.0, p.above, p.above_s, p.above_noise))
        crossings.push_back(p);
    }
  return crossings;
}

namespace {

// What would make the set calibrate: for one pair, removing either; for several, the
// fewest curves whose removal leaves no crossing pair (greedy: the curve in most pairs
// first).
std::string crossing_remedy(const std::vector<CrossingPair>& crossings, const CrossingPair& clearest) {
  if (crossings.size() == 1)
    return fmt::format("remove '{}' or '{}', or check their labels and data", clearest.a->label, clearest.b->label);
  std::vector<const CurveResult*> removed;
  std::vector<CrossingPair> left = crossings;
  while (!left.empty()) {
    std::map<const CurveResult*, int> count;
    for (const CrossingPair& p : left) ++count[p.a], ++count[p.b];
    const CurveResult* most = std::max_element(count.begin(), count.end(), [](const auto& x, const auto& y) {
                                 return x.second < y.second || (x.second == y.second && x.first->first_line > y.first->first_line);
                               })->first;
    removed.push_back(most);
    left.erase(std::remove_if(left.begin(), left.end(), [&](const CrossingPair& p) { return p.a == most || p.b == most; }),
               left.end());
  }
  std::string names, pairs;
  for (const CurveResult* x : removed) names += (names.empty() ? "'" : ", '") + x->label + "'";
  for (const CrossingPair& p : crossings) pairs += fmt::format("{}'{}' and '{}'", pairs.empty() ? "" : ", ", p.a->label, p.b->label);
  return fmt::format("{} pairs cross ({}); removing {} leaves none; or check the labels and data of these curves",
                     crossings.size(), pairs, names);
}

// The refusal of a set with crossings: the clearest one named, with the remedy.
[[noreturn]] void refuse_crossings(const CurveSet& set, const std::vector<CrossingPair>& crossings) {
  const auto clear = [](const CrossingPair& p) { return std::min(p.below - p.below_noise, p.above - p.above_noise); };
  const CrossingPair& c = *std::max_element(crossings.begin(), crossings.end(),
                                            [&](const auto& x, const auto& y) { return clear(x) < clear(y); });
  const CurveResult& first = c.a->first_line < c.b->first_line ? *c.a : *c.b;
  const CurveResult& second = &first == c.a ? *c.b : *c.a;
  throw Refusal(fmt::format(
      "{}: curves {} and {} cross: '{}' lies {:.3g} above '{}' at slip {:.3f} and {:.3g} below it at slip {:.3f}, "
      "each more than their fits' residuals and standard errors explain ({:.2g} and {:.2g}); soils of a family are "
      "ordered (a better soil is above a worse one at every slip): {}",
      set.file, where(first), where(second), c.b->label, c.above, c.a->label, c.above_s, c.below, c.below_s,
      c.above_noise, c.below_noise, crossing_remedy(crossings, c)),
      {c.a->label, c.b->label}, {c.above_s, c.below_s});
}

}  // namespace

void check_data(const CurveSet& set, const CalibrationOptions& o, CalibrationResult& r) {
  check_ends_above_zero(set, o, r);
  check_copies(set, o, r);
  const std::vector<CrossingPair> crossings = find_crossings(set, o, r);
  if (!crossings.empty()) refuse_crossings(set, crossings);
}

}  // namespace traction::calib::detail
