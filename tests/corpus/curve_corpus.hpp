#pragma once
// A corpus of realistic reference-curve sets, the kind users bring to `calibrate`,
// each with its ground truth. Test and benchmark code only: the
// library is not installed.
//
// Source models (kappa' = bias-free net traction ratio, s = slip):
//   Brixius            kappa' = NT(s) + 1/B_n (calib/brixius.hpp), B_n in 6..90;
//                      rho_e = 1/B_n, rho_i = 0.04.
//   Wismer-Luth        kappa' = 0.75 (1 - e^(-0.3 C_n s)), C_n in 5..60;
//                      rho_e = 1.2/C_n clamped to [0.03, 0.15] (their motion resistance
//                      1.2/C_n + 0.04 without its tyre part), rho_i = 0.04.
//   Janosi-Hanamoto    kappa' = k_max (1 - K/(s L) (1 - e^(-s L/K))), L = 0.5 m,
//                      K = 0.01..0.05 m, k_max 0.35..0.9; kappa'(0) = 0 (the limit).
//   two-exponential    the paper's model through the origin,
//                      kappa' = c0 (1 - e^(-b0 s)) + c1 (1 - e^(-b1 s)), q >= 0.
//   Schreiber-Kutzbach kappa' = a (1 - e^(-c s)) + d s, the linear part falling
//                      (d in -0.3..0) or rising (0..0.15) for the whole set.
// Except for Brixius and Wismer-Luth, rho_e falls from 0.15 (weakest soil) to 0.03
// (strongest) and rho_i is drawn per set in 0.02..0.05.
//
// Ordered sets. The curves of a set come from one model with parameters that are
// each monotone in a soil strength t in [0, 1] between two per-set end points; every
// parameter raises kappa'(s) for s > 0, so a stronger soil lies above a weaker one at
// every slip (checked on the true functions at 600 slips in (0, 0.6] when a set is
// made; a set that fails is drawn again). Near s = 0 all curves meet at 0, so noisy
// data of neighbours do overlap there. Sets with close neighbours (index % 8 == 6,
// close_neighbours): curves that crowd at s = 0.5, closer than the noise and the
// rounding there, as firm soils do: Wismer-Luth with C_n from 15..30 to 45..90, or
// one exponential c0 (1 - e^(-b0 s)) with c0 in 0.55..0.8 common to the set and b0
// from 4..8 to 25..45. In every ordered set only the order at every slip is required:
// the levels at s = 0.5 are drawn at random gaps in the ladder's range, with no minimum
// spacing, so neighbours closer than the noise and the rounding occur in any set.
//
// Degradations, one draw per set (a set comes from one source): values rounded to 2,
// 3 or 4 decimals or written in full; Gaussian noise of sd 0.002..0.005 or none;
// "digitised from a figure" (slip read with an error of sd 0.002 and written to 3
// decimals, kappa' to 2 or 3); per curve 12..40 irregularly spaced slips, starting
// at 0 or at 0.005..0.05 and ending at 0.5, at 0.5..0.6 or at 0.4..0.5; 3..12 curves
// written in random order, sometimes with every row of the file shuffled
// (interleaved curves) or the rows of each curve shuffled.
//
// Sets that must be refused (every fourth set, index % 4 == 3, cycling through the
// kinds): kCrossing, an ordered Janosi-Hanamoto, two-exponential or Schreiber-Kutzbach
// set with one curve replaced by one whose true function crosses another curve's where
// the data show it: inside [0.03, 0.5] and the slip range both curves have points in,
// by more than 0.02 + 3 sd of the noise and the rounding on each side, at 3 points of
// the two curves on each side at least (every pair whose true curves cross where both
// have data is listed, and a refusal may name any of them); kCopy, an
// ordered set plus an exact copy of one curve's rows under a second label; kNearCopy,
// the same with every kappa' of the copy raised by 1e-6 (both written in full).
//
// Random numbers: std::mt19937_64 (its output is fixed by the standard) with the
// uniform and normal transforms written here (53-bit mantissa; Box-Muller), not the
// std:: distributions, whose output differs between standard libraries. Set i of a
// corpus with seed S comes from the seed splitmix64(S + i), so one set can be made
// again alone.
//
// Example:
//   traction::corpus::GeneratedSet g = traction::corpus::generate_set(20261216, 7);
//   if (g.expect == traction::corpus::Expect::kCalibrate) calibrate(g.set, options);
//   double truth = g.truth[0](0.2);   // kappa'_true of the first true curve at 20 % slip

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "traction/calib/curves_csv.hpp"

namespace traction::corpus {

enum class SourceModel { kBrixius, kWismerLuth, kJanosiHanamoto, kTwoExponential, kSchreiberKutzbach };
inline constexpr int kSourceModelCount = 5;
const char* to_string(SourceModel m) noexcept;

// What a correct calibration does with the set.
enum class Expect { kCalibrate, kCrossing, kCopy, kNearCopy };
const char* to_string(Expect e) noexcept;

// Deterministic random numbers with portable transforms (see the header comment).
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  double uniform();                    // [0, 1), 53 random bits
  double uniform(double lo, double hi);  // [lo, hi)
  int integer(int lo, int hi);         // lo..hi inclusive
  bool chance(double p) { return uniform() < p; }
  double normal();                     // standard normal, Box-Muller
 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

std::uint64_t splitmix64(std::uint64_t x) noexcept;

// One true curve: its model and parameters (meaning per model, see true_kappa_prime).
struct TrueCurve {
  std::string label;
  SourceModel model = SourceModel::kBrixius;
  // Brixius: {B_n}; Wismer-Luth: {C_n}; Janosi-Hanamoto: {k_max, K};
  // two-exponential: {c0, b0, c1, b1}; Schreiber-Kutzbach: {a, c, d}.
  std::array<double, 4> p{};
  double rho_e = 0.0;

  double operator()(double s) const noexcept;  // kappa'_true(s)
  std::string describe() const;                // e.g. "Janosi-Hanamoto k_max=0.61 K=0.023"
};

// kappa'_true(s) of a model with parameters p (see TrueCurve::p).
double true_kappa_prime(SourceModel m, const std::array<double, 4>& p, double s) noexcept;

struct Degradation {
  int decimals = 0;          // kappa' (and slip) rounded to this many decimals; 0: in full
  double noise_sd = 0.0;     // Gaussian noise on kappa'
  bool digitised = false;    // slip read with an error, see the header comment
  bool rows_interleaved = false;  // every row of the file shuffled
  bool rows_shuffled = false;     // rows of each curve shuffled
  std::string describe() const;
};

// Where two true curves cross.
struct Crossing {
  std::string first, second;  // labels
  double slip = 0.0;          // first sign change of their difference
};

struct GeneratedSet {
  std::uint64_t seed = 0;  // the set's own seed
  int index = 0;
  SourceModel model = SourceModel::kBrixius;
  Expect expect = Expect::kCalibrate;
  bool close_neighbours = false;   // curves that crowd at s = 0.5 (see the header comment)
  std::string why;                 // for sets to refuse: what is wrong, in words
  std::vector<Crossing> crossings; // kCrossing: every crossing pair of true curves
  std::string copy_of, copy_label; // kCopy / kNearCopy: original and copy labels
  Degradation degradation;
  std::vector<TrueCurve> truth;    // one per curve of the file (a copy is listed too)
  double rho_i = 0.04;
  std::string csv;                 // the file's text
  calib::CurveSet set;             // parse_curves_csv(csv, name())
  std::string name() const;        // e.g. "set007-janosi_hanamoto.csv"
  std::string describe() const;    // one line: index, model, expect, curves, degradation
};

// Set `index` of the corpus with seed `corpus_seed`. Throws std::runtime_error if the
// generated text is refused by the reader (a bug in the generator).
GeneratedSet generate_set(std::uint64_t corpus_seed, int index);

// Every pair of curves whose true functions cross on (s_lo, s_hi]: sign changes of the
// difference on a grid of 600 slips, each side beyond `margin`.
std::vector<Crossing> find_crossings(const std::vector<TrueCurve>& curves, double s_lo, double s_hi,
                                     double margin);

// One curve on its own (for per-curve fit tests): true curve plus degraded points,
// slip ascending. Curve `index` of the stream with seed `corpus_seed`; the source model
// cycles through all five.
struct GeneratedCurve {
  TrueCurve truth;
  Degradation degradation;
  std::vector<double> slip, kappa_prime;
  std::string describe() const;
};
GeneratedCurve generate_curve(std::uint64_t corpus_seed, int index);

}  // namespace traction::corpus
