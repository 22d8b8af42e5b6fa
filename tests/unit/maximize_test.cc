// traction::fit::maximize_bounded, the independent reference the set-point tests use.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "traction/fit/maximize.hpp"

namespace traction::fit {
namespace {

TEST(MaximizeBounded, FindsAnInteriorMaximum) {
  const auto m = maximize_bounded([](double s) { return -(s - 0.2) * (s - 0.2); }, 0.0, 0.5, 1e-10);
  EXPECT_NEAR(m.x, 0.2, 1e-8);
  EXPECT_NEAR(m.value, 0.0, 1e-15);
  EXPECT_GT(m.evaluations, 0);
  EXPECT_FALSE(m.message.empty());
}

TEST(MaximizeBounded, FindsMaximaAtTheBounds) {
  const auto up = maximize_bounded([](double s) { return s; }, 0.1, 0.5, 1e-10);
  EXPECT_NEAR(up.x, 0.5, 1e-9);
  const auto down = maximize_bounded([](double s) { return -s; }, 0.1, 0.5, 1e-10);
  EXPECT_NEAR(down.x, 0.1, 1e-9);
}

TEST(MaximizeBounded, FindsTheGlobalOfSeveralMaxima) {
  // A local maximum near 0.1 and the global one near 0.4.
  const auto f = [](double s) {
    return std::exp(-std::pow((s - 0.1) / 0.03, 2)) + 1.2 * std::exp(-std::pow((s - 0.4) / 0.03, 2));
  };
  const auto m = maximize_bounded(f, 0.0, 0.5, 1e-10);
  EXPECT_NEAR(m.x, 0.4, 1e-7);
}

TEST(MaximizeBounded, AnswersForADegenerateInterval) {
  const auto m = maximize_bounded([](double s) { return 2 * s; }, 0.3, 0.3, 1e-9);
  EXPECT_EQ(m.x, 0.3);
  EXPECT_EQ(m.value, 0.6);
  EXPECT_EQ(m.evaluations, 1);
}

TEST(MaximizeBounded, NeverReturnsAWorsePointThanItSaw) {
  // Flat with a narrow spike: the result's value is the function at the result.
  const auto f = [](double s) { return std::fabs(s - 0.123) < 1e-3 ? 1.0 : 0.0; };
  const auto m = maximize_bounded(f, 0.0, 0.5, 1e-9);
  EXPECT_EQ(m.value, f(m.x));
}

TEST(MaximizeBounded, RejectsBadArguments) {
  const auto f = [](double s) { return s; };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(maximize_bounded(f, 0.5, 0.1, 1e-9), std::invalid_argument);
  EXPECT_THROW(maximize_bounded(f, nan, 0.5, 1e-9), std::invalid_argument);
  EXPECT_THROW(maximize_bounded(f, 0.0, std::numeric_limits<double>::infinity(), 1e-9),
               std::invalid_argument);
  EXPECT_THROW(maximize_bounded(f, 0.0, 0.5, 0.0), std::invalid_argument);
  EXPECT_THROW(maximize_bounded(f, 0.0, 0.5, nan), std::invalid_argument);
}

}  // namespace
}  // namespace traction::fit
