// Slip (eq. 5), tyre deflection and dynamic radius (eqs. 11, 12) and the rear-load
// balance (eq. 10) against hand-computed values.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "traction/runtime/slip.hpp"
#include "traction/runtime/tyre.hpp"

namespace {

using namespace traction::runtime;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Slip, DrivingAndBrakingBranchesOfEq5) {
  // Driving: rim 0.75 * 3 = 2.25 m/s > v = 2: s = 1 - 2 / 2.25 = 1/9.
  SlipResult<double> r = wheel_slip(2.0, 3.0, 0.75);
  ASSERT_EQ(r.status, SlipStatus::kValid);
  EXPECT_NEAR(r.slip, 1.0 / 9.0, 1e-15);
  // Braking: rim 2 m/s < v = 2.25: s = -1 + 2 / 2.25 = -1/9.
  r = wheel_slip(2.25, 2.0 / 0.75, 0.75);
  ASSERT_EQ(r.status, SlipStatus::kValid);
  EXPECT_NEAR(r.slip, -1.0 / 9.0, 1e-15);
  EXPECT_EQ(wheel_slip(2.0, 2.0 / 0.8, 0.8).slip, 0.0);  // pure rolling
  EXPECT_EQ(wheel_slip(3.0, 0.0, 0.8).slip, -1.0);       // locked wheel
  EXPECT_EQ(wheel_slip(0.0, 5.0, 0.8).slip, 1.0);        // spinning on the spot
  // Reversing: eq. (5) works on magnitudes.
  EXPECT_NEAR(wheel_slip(-2.0, -3.0, 0.75).slip, 1.0 / 9.0, 1e-15);
}

TEST(Slip, IsContinuousThroughPureRolling) {
  const double r_d = 0.75, v = 2.0;
  for (double eps : {1e-3, 1e-6, 1e-9}) {
    const double up = wheel_slip(v, (v / r_d) * (1 + eps), r_d).slip;
    const double down = wheel_slip(v, (v / r_d) * (1 - eps), r_d).slip;
    EXPECT_NEAR(up, eps / (1 + eps), 1e-12);
    EXPECT_NEAR(down, -eps, 1e-12);
  }
}

TEST(Slip, StandstillDirectionAndBadInputsHaveAStatus) {
  EXPECT_EQ(wheel_slip(0.0, 0.0, 0.8).status, SlipStatus::kStandstill);
  EXPECT_EQ(wheel_slip(0.01, 0.02, 0.8).status, SlipStatus::kStandstill);  // below 5 cm/s
  EXPECT_EQ(wheel_slip(0.0, 0.0, 0.8, 0.0).status, SlipStatus::kStandstill);
  EXPECT_EQ(wheel_slip(0.01, 0.02, 0.8, 0.001).status, SlipStatus::kValid);
  EXPECT_EQ(wheel_slip(2.0, -3.0, 0.8).status, SlipStatus::kOppositeDirection);
  EXPECT_EQ(wheel_slip(-2.0, 3.0, 0.8).status, SlipStatus::kOppositeDirection);
  EXPECT_EQ(wheel_slip(kNaN, 3.0, 0.8).status, SlipStatus::kInvalidInput);
  EXPECT_EQ(wheel_slip(2.0, kInf, 0.8).status, SlipStatus::kInvalidInput);
  EXPECT_EQ(wheel_slip(2.0, 3.0, 0.0).status, SlipStatus::kInvalidInput);
  EXPECT_EQ(wheel_slip(2.0, 3.0, -0.8).status, SlipStatus::kInvalidInput);
  EXPECT_EQ(wheel_slip(2.0, 3.0, 0.8, kNaN).status, SlipStatus::kInvalidInput);
  EXPECT_EQ(wheel_slip(2.0, 3.0, 0.8, -1.0).status, SlipStatus::kInvalidInput);
  EXPECT_EQ(wheel_slip(kNaN, 3.0, 0.8).slip, 0.0);
  EXPECT_EQ(wheel_slip(2.0f, 3.0f, 0.8f).status, SlipStatus::kValid);
}

TEST(Tyre, DeflectionOfTheWorkedExample) {
  // docs/method.md: r0 = 0.8 m, b = 0.467 m, p = 1.2 bar, 20 kN: about 61 mm. By hand:
  // 2 pi 1e5 1.2 = 753982.24; sqrt(0.8 0.467 / 2) = 0.43220366; stiffness 325873.88 N/m.
  const auto tyre = TyreModel<double>::from({0.8, 0.467, 1.2});
  ASSERT_TRUE(tyre.valid);
  const TyreResult<double> df = tyre.deflection(20000.0);
  ASSERT_EQ(df.status, TyreStatus::kValid);
  EXPECT_NEAR(df.value, 20000.0 / 325873.88, 1e-7);
  EXPECT_NEAR(df.value, 0.061, 0.001);
  EXPECT_NEAR(tyre.dynamic_radius(20000.0).value, 0.8 - 20000.0 / 325873.88, 1e-7);
  // Linear in the load.
  EXPECT_NEAR(tyre.deflection(10000.0).value, df.value / 2, 1e-15);
  const auto f = TyreModel<float>::from({0.8f, 0.467f, 1.2f});
  EXPECT_NEAR(f.dynamic_radius(20000.0f).value, 0.7386f, 1e-4f);
}

TEST(Tyre, BadParametersAndLoadsHaveAStatus) {
  EXPECT_FALSE(TyreModel<double>::from({0.0, 0.467, 1.2}).valid);
  EXPECT_FALSE(TyreModel<double>::from({0.8, -0.4, 1.2}).valid);
  EXPECT_FALSE(TyreModel<double>::from({0.8, 0.467, 0.0}).valid);
  EXPECT_FALSE(TyreModel<double>::from({kNaN, 0.467, 1.2}).valid);
  EXPECT_FALSE(TyreModel<double>::from({0.8, 0.467, kInf}).valid);
  EXPECT_EQ(TyreModel<double>().dynamic_radius(1000.0).status, TyreStatus::kBadParams);
  const auto tyre = TyreModel<double>::from({0.8, 0.467, 1.2});
  EXPECT_EQ(tyre.dynamic_radius(0.0).status, TyreStatus::kBadLoad);
  EXPECT_EQ(tyre.dynamic_radius(-100.0).status, TyreStatus::kBadLoad);
  EXPECT_EQ(tyre.dynamic_radius(kNaN).status, TyreStatus::kBadLoad);
  // Half the radius: 0.4 m * 325873.88 N/m = 130 kN.
  EXPECT_EQ(tyre.dynamic_radius(120000.0).status, TyreStatus::kValid);
  EXPECT_EQ(tyre.dynamic_radius(140000.0).status, TyreStatus::kCrushed);
  EXPECT_EQ(tyre.dynamic_radius(140000.0).value, 0.0);
}

TEST(RearLoads, NormalForceBalance) {
  const double m = 6500.0, g = 9.80665;
  RearLoads<double> r = rear_wheel_loads(LoadBalance<double>{m, 15000.0, 14000.0});
  ASSERT_EQ(r.status, LoadStatus::kValid);
  EXPECT_NEAR(r.left, (m * g - 29000.0) / 2, 1e-9);
  EXPECT_EQ(r.left, r.right);
  // Hitch pulled down by 4 kN, body accelerating upwards at 0.5 m/s^2, 0.1 rad slope.
  r = rear_wheel_loads(LoadBalance<double>{m, 15000.0, 14000.0, 4000.0, 0.5, 0.1});
  ASSERT_EQ(r.status, LoadStatus::kValid);
  EXPECT_NEAR(r.left + r.right, m * (g * std::cos(0.1) + 0.5) + 4000.0 - 29000.0, 1e-9);
}

TEST(RearLoads, BadInputsHaveAStatus) {
  const double m = 6500.0;
  EXPECT_EQ(rear_wheel_loads(LoadBalance<double>{m, 0.0, 14000.0}).status, LoadStatus::kFrontLoad);
  EXPECT_EQ(rear_wheel_loads(LoadBalance<double>{m, 15000.0, -1.0}).status, LoadStatus::kFrontLoad);
  // Front axle carrying the whole tractor: nothing left for the rear.
  EXPECT_EQ(rear_wheel_loads(LoadBalance<double>{m, 32000.0, 32000.0}).status, LoadStatus::kRearLoad);
  EXPECT_EQ(rear_wheel_loads(LoadBalance<double>{0.0, 15000.0, 14000.0}).status,
            LoadStatus::kInvalidInput);
  EXPECT_EQ(rear_wheel_loads(LoadBalance<double>{m, kNaN, 14000.0}).status, LoadStatus::kInvalidInput);
  EXPECT_EQ(rear_wheel_loads(LoadBalance<double>{m, 15000.0, 14000.0, kInf}).status,
            LoadStatus::kInvalidInput);
  EXPECT_EQ(rear_wheel_loads(LoadBalance<double>{m, 15000.0, 14000.0, 0.0, 0.0, 1.6}).status,
            LoadStatus::kInvalidInput);
  LoadBalance<double> no_gravity{m, 15000.0, 14000.0};
  no_gravity.gravity = 0.0;
  EXPECT_EQ(rear_wheel_loads(no_gravity).status, LoadStatus::kInvalidInput);
}

}  // namespace
