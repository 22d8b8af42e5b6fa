// The supervisor with multi-point identification (Identification::kWindow): the paper's
// soil sequence with noisy estimates against each soil's optimum computed here, a slow
// soil drift the paper's threshold never sees, the single-point fallback, and the
// checks of the new configuration.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <type_traits>
#include <vector>

#include "runtime_test_families.hpp"
#include "traction/runtime/supervisor.hpp"

namespace traction::runtime {
namespace {

constexpr int kW = 16;
static_assert(std::is_trivially_copyable_v<SupervisorState<float, kW>>);
static_assert(sizeof(SupervisorState<float>) <= 64, "no window: the paper's state");
static_assert(sizeof(SupervisorState<float, kW>) <= 288, "16 points of 3 floats and the block sums");

template <typename T>
T optimum(const Family<T>& fam, const SupervisorConfig<T>& c, T k, T rho_e) {
  const auto r = optimal_setpoint(SetpointInput<T>{fam.params_at(k), rho_e, c.rho_i, c.sigma, fam.slip_max()}, c.search);
  EXPECT_EQ(r.status, Status::kOk);
  return r.setpoint;
}

// An ideal slip controller on soil k with white estimation noise on kappa' (drive
// torques) and rho_e (draft, acceleration).
template <typename T>
struct NoisyPlant {
  const Family<T>* fam;
  T k, rho_e;
  std::mt19937 rng{7};
  std::normal_distribution<double> noise{0.0, 1.0};
  double sigma = 0.0;
  Measurement<T> measure(T slip) {
    const T y = fam->kappa_prime(k, slip) + T(sigma * noise(rng));
    const T rho = rho_e + T(sigma * noise(rng));
    return {slip, y - rho, rho, Status::kOk};
  }
};

struct SoilRun {
  std::vector<double> update_times;  // updates for a new curve (not refinements)
  int refinements = 0;
  double error[3];  // |set-point - optimum| shortly before each soil ends
};

// The paper's sequence (soil I until 16 s, II until 29 s, III until 40 s).
template <typename T, int W>
SoilRun paper_sequence(Identification mode, double sigma) {
  const auto fam = Family<T>::make(testing::two_exponential_family().cast<T>());
  EXPECT_TRUE(fam.ok());
  SupervisorConfig<T> cfg;
  cfg.identification = mode;
  SupervisorState<T, W> st = supervisor_start<W>(cfg);
  const T soil_k[3] = {T(24), T(13), T(2)};
  const T soil_rho[3] = {T(0.03), T(0.06), T(0.08)};
  NoisyPlant<T> plant{&fam, soil_k[0], soil_rho[0]};
  plant.sigma = sigma;
  SoilRun run{};
  T slip = st.setpoint;
  const T dt = T(0.01);
  for (int i = 1; i <= 4000; ++i) {
    const double t = i * 0.01;
    const int soil = t < 16 ? 0 : t < 29 ? 1 : 2;
    plant.k = soil_k[soil];
    plant.rho_e = soil_rho[soil];
    const SupervisorOutput<T> out = supervisor_step(fam, cfg, st, dt, plant.measure(slip));
    EXPECT_NE(out.event, Event::kUpdateFailed) << status_name(out.status) << " at " << t;
    EXPECT_NE(out.event, Event::kRejected) << status_name(out.status) << " at " << t;
    if (out.event == Event::kUpdated) {
      EXPECT_NE(out.trigger, Trigger::kFitQuality) << "a false re-plan at " << t;
      if (out.trigger == Trigger::kRefinement) {
        ++run.refinements;
      } else {
        run.update_times.push_back(t);
      }
    }
    slip = out.setpoint;
    for (int s = 0; s < 3; ++s)
      if (std::fabs(t - (s == 0 ? 15.9 : s == 1 ? 28.9 : 39.9)) < 0.005)
        run.error[s] = std::fabs(static_cast<double>(out.setpoint - optimum(fam, cfg, plant.k, plant.rho_e)));
  }
  return run;
}

template <typename T>
void window_against_single_point() {
  const double sigma = 0.01;  // per 10 ms estimate, in kappa' and in rho_e
  const SoilRun win = paper_sequence<T, kW>(Identification::kWindow, sigma);
  const SoilRun one = paper_sequence<T, kW>(Identification::kSinglePoint, sigma);
  // One update per soil: after collection (the window is full by then) and W window
  // intervals after each change, which the estimate shows at once here; then one
  // refinement each at the new set-point.
  ASSERT_EQ(win.update_times.size(), 3u);
  EXPECT_EQ(win.refinements, 3);
  EXPECT_NEAR(win.update_times[0], 5.0, 0.011);
  EXPECT_NEAR(win.update_times[1], 16.0 + kW * 0.05, 0.06);
  EXPECT_NEAR(win.update_times[2], 29.0 + kW * 0.05, 0.06);
  double sum_win = 0.0, sum_one = 0.0;
  for (int s = 0; s < 3; ++s) {
    EXPECT_LT(win.error[s], 0.004) << "soil " << s;  // 0.4 slip points
    sum_win += win.error[s];
    sum_one += one.error[s];
  }
  // The single point takes one noisy estimate for the curve.
  EXPECT_LT(sum_win, 0.5 * sum_one);
}

TEST(RuntimeSupervisorWindow, PaperSequenceWithNoiseDouble) { window_against_single_point<double>(); }
TEST(RuntimeSupervisorWindow, PaperSequenceWithNoiseFloat) { window_against_single_point<float>(); }

// Noise-free, the window finds each soil's curve exactly.
TEST(RuntimeSupervisorWindow, NoiseFreeEndsAtEachOptimum) {
  const SoilRun win = paper_sequence<double, kW>(Identification::kWindow, 0.0);
  ASSERT_EQ(win.update_times.size(), 3u);
  EXPECT_LE(win.refinements, 3);
  for (int s = 0; s < 3; ++s) EXPECT_LT(win.error[s], 1e-5) << "soil " << s;
}

// A soil that drifts slowly from curve 14 to 11: kappa never moves by delta_kappa, so
// the paper's supervisor keeps its first set-point; the window's fit-quality check
// follows the drift.
TEST(RuntimeSupervisorWindow, FollowsASlowDriftThePaperThresholdMisses) {
  const auto fam = Family<double>::make(testing::two_exponential_family());
  double final_error[2] = {0, 0};
  int updates[2] = {0, 0};
  for (const Identification mode : {Identification::kSinglePoint, Identification::kWindow}) {
    const int m = mode == Identification::kWindow ? 1 : 0;
    SupervisorConfig<double> cfg;
    cfg.identification = mode;
    SupervisorState<double, kW> st = supervisor_start<kW>(cfg);
    NoisyPlant<double> plant{&fam, 14.0, 0.05};
    plant.sigma = 0.003;
    double slip = st.setpoint;
    for (int i = 1; i <= 4000; ++i) {
      const double t = i * 0.01;
      plant.k = 14.0 - 3.0 * std::clamp((t - 10.0) / 20.0, 0.0, 1.0);
      const auto out = supervisor_step(fam, cfg, st, 0.01, plant.measure(slip));
      updates[m] += out.event == Event::kUpdated ? 1 : 0;
      slip = out.setpoint;
    }
    final_error[m] = std::fabs(slip - optimum(fam, cfg, 11.0, 0.05));
    // The premise: the drift moves kappa at the held slip by less than delta_kappa.
    if (m == 0) {
      ASSERT_LT(fam.kappa_prime(14.0, slip) - fam.kappa_prime(11.0, slip), cfg.delta_kappa);
    }
  }
  // The paper's: after collection, and once more when kappa rose with the slip to the
  // new set-point (a re-plan on the same soil), never for the drift.
  EXPECT_LE(updates[0], 2);
  EXPECT_GE(updates[1], 3);  // re-planned along the drift
  EXPECT_LE(updates[1], 40);  // but not every window
  EXPECT_LT(final_error[1], 0.002);
  EXPECT_GT(final_error[0], 10.0 * final_error[1]);  // measured: 1.05 against 0.03 slip points
}

// A window that gives no curve (here: one rejected outlier leaves 7 points for a
// min_points of 8) hands over to the paper's look-up on the current estimate.
TEST(RuntimeSupervisorWindow, FallsBackToTheSinglePointLookUp) {
  const auto fam = Family<double>::make(testing::two_exponential_family());
  for (const bool outlier : {false, true}) {
    SupervisorConfig<double> cfg;
    cfg.identification = Identification::kWindow;
    cfg.collection_time = 0.5;
    cfg.fit.scale_floor = 0.02;  // keeps the last window point, a mix of curves 9 and 12
    constexpr int kSmall = 8;
    SupervisorState<double, kSmall> st = supervisor_start<kSmall>(cfg);
    const double s = 0.15;
    SupervisorOutput<double> out{};
    int i = 0;
    do {
      ++i;
      const double k = i >= 50 ? 12.0 : 9.0;  // the estimate at the end of collection is another curve
      double y = fam.kappa_prime(k, s);
      if (outlier && i == 12) y += 0.5;
      out = supervisor_step(fam, cfg, st, 0.01, {s, y - 0.05, 0.05, Status::kOk});
    } while (out.phase == Phase::kCollecting && i < 200);
    ASSERT_EQ(out.event, Event::kUpdated) << status_name(out.status);
    if (outlier) {
      EXPECT_NEAR(st.index, 12.0, 1e-6);  // the look-up of the current estimate
    } else {
      EXPECT_NEAR(st.index, 9.0, 0.5);  // the window's curve
    }
  }
}

// Estimates flagged invalid never enter the window: after a collection without a valid
// one the first curve comes once W valid window intervals have passed.
TEST(RuntimeSupervisorWindow, InvalidEstimatesDoNotFillTheWindow) {
  const auto fam = Family<double>::make(testing::two_exponential_family());
  SupervisorConfig<double> cfg;
  cfg.identification = Identification::kWindow;
  cfg.collection_time = 1.0;
  SupervisorState<double, kW> st = supervisor_start<kW>(cfg);
  double first_update = -1.0;
  for (int i = 1; i <= 400 && first_update < 0; ++i) {
    const double t = i * 0.01;
    const Status estimate = t > 2.0 ? Status::kOk : Status::kWarmingUp;
    const auto out = supervisor_step(fam, cfg, st, 0.01, {0.15, fam.kappa_prime(7.0, 0.15) - 0.05, 0.05, estimate});
    if (out.event == Event::kUpdated) first_update = t;
  }
  EXPECT_NEAR(first_update, 2.0 + kW * 0.05, 0.06);
  EXPECT_NEAR(st.index, 7.0, 1e-6);
}

TEST(RuntimeSupervisorWindow, ConfigurationChecks) {
  const auto fam = Family<double>::make(testing::two_exponential_family());
  SupervisorConfig<double> cfg;
  cfg.identification = Identification::kWindow;
  const Measurement<double> m{0.15, 0.3, 0.05, Status::kOk};
  // A state without a window, or with fewer points than a fit needs.
  SupervisorState<double> none = supervisor_start(cfg);
  auto out = supervisor_step(fam, cfg, none, 0.01, m);
  EXPECT_EQ(out.event, Event::kRejected);
  EXPECT_EQ(out.status, Status::kOutOfRange);
  SupervisorState<double, 4> four = supervisor_start<4>(cfg);
  EXPECT_EQ(supervisor_step(fam, cfg, four, 0.01, m).status, Status::kOutOfRange);
  cfg.fit.min_points = 4;
  EXPECT_EQ(supervisor_step(fam, cfg, four, 0.01, m).event, Event::kNone);
  for (auto field : {&SupervisorConfig<double>::window_interval, &SupervisorConfig<double>::replan_threshold}) {
    auto bad = cfg;
    bad.*field = std::nan("");
    EXPECT_EQ(check_config(bad, 0.5), Status::kNotFinite);
    bad.*field = -0.1;
    EXPECT_EQ(check_config(bad, 0.5), Status::kOutOfRange);
  }
  auto bad = cfg;
  bad.window_interval = 0.0;
  EXPECT_EQ(check_config(bad, 0.5), Status::kOutOfRange);
  bad = cfg;
  bad.fit.outlier_threshold = 0.5;
  EXPECT_EQ(check_config(bad, 0.5), Status::kOutOfRange);
  bad = cfg;
  bad.identification = static_cast<Identification>(7);
  EXPECT_EQ(check_config(bad, 0.5), Status::kOutOfRange);
}

}  // namespace
}  // namespace traction::runtime
