// The C interface's checks of its inputs and its dispatch on the table's terms, against
// the C++ runtime directly (the byte-for-byte comparison of whole runs is
// tests/c_api.tests.cmake).
#include <gtest/gtest.h>

#include <cstring>

#include "traction/c/traction.h"
#include "traction/calib/codegen.hpp"
#include "traction/runtime/family.hpp"
#include "traction/runtime/generated_calibration.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"

namespace {

namespace rt = traction::runtime;

static_assert(TRACTION_SCHEMA_VERSION == traction::calib::kHeaderSchemaVersion,
              "the C interface reads the schema the generator writes");
static_assert(TRACTION_SCHEMA_VERSION == rt::kGeneratedSchemaVersion);

// The committed table as the C header would hold it (each double rounded to float).
traction_table committed_table() {
  traction_table t{};
  t.schema_version = TRACTION_SCHEMA_VERSION;
  t.input_sha256 = traction::generated::kInputSha256;
  t.model = traction::generated::kModel;
  t.method = traction::generated::kMethod;
  t.curve_count = traction::generated::kCurveCount;
  t.slip_max = static_cast<float>(traction::generated::kSlipMax);
  for (int i = 0; i < TRACTION_PARAM_COUNT; ++i)
    for (int j = 0; j < 3; ++j) t.subparameters[i][j] = static_cast<float>(traction::generated::kSubparameters[i][j]);
  return t;
}

TEST(CInterface, RefusesWhatIsNotATable) {
  traction_family f;
  traction_table t = committed_table();
  EXPECT_EQ(traction_family_init(&f, nullptr), TRACTION_OUT_OF_RANGE);
  EXPECT_EQ(traction_family_status(&f), TRACTION_OUT_OF_RANGE);  // why it was refused
  EXPECT_EQ(traction_lookup(&f, 0.12f, 0.4f, 0.05f).status, TRACTION_INVALID_FAMILY);
  t.schema_version = 99;
  EXPECT_EQ(traction_family_init(&f, &t), TRACTION_OUT_OF_RANGE);
  t = committed_table();
  t.model = "three_exponential";
  EXPECT_EQ(traction_family_init(&f, &t), TRACTION_OUT_OF_RANGE);
  EXPECT_EQ(traction_lookup(&f, 0.12f, 0.4f, 0.05f).status, TRACTION_INVALID_FAMILY);
  t = committed_table();
  t.subparameters[0][0] = -1.0f;  // a0 < 0 at k = 1
  EXPECT_EQ(traction_family_init(&f, &t), TRACTION_NEGATIVE_PARAMETER);
  EXPECT_EQ(traction_family_init(nullptr, &t), TRACTION_OUT_OF_RANGE);
}

TEST(CInterface, StorageThatHoldsNoObjectIsRefusedNotRead) {
  traction_family f;
  std::memset(&f, 0, sizeof f);  // a static that was never initialised
  EXPECT_EQ(traction_family_status(&f), TRACTION_INVALID_FAMILY);
  EXPECT_EQ(traction_lookup(&f, 0.12f, 0.4f, 0.05f).status, TRACTION_INVALID_FAMILY);
  traction_curve q{0.8f, 0.8f, 10.0f, 0.0f, 0.0f, 0.0f};
  EXPECT_EQ(traction_setpoint(&f, &q, 0.05f, 0.04f, 0.25f).status, TRACTION_INVALID_FAMILY);
  traction_estimator e;
  std::memset(&e, 0, sizeof e);
  traction_estimator_input in{};
  const traction_estimate est = traction_estimator_step(&e, &in);
  EXPECT_EQ(est.status, TRACTION_INVALID_CONFIG);
  EXPECT_EQ(traction_estimator_init(&e, nullptr), TRACTION_INVALID_CONFIG);  // the default config has no mass
  EXPECT_EQ(traction_lookup(nullptr, 0.12f, 0.4f, 0.05f).status, TRACTION_INVALID_FAMILY);
  EXPECT_EQ(traction_setpoint(nullptr, &q, 0.05f, 0.04f, 0.25f).status, TRACTION_INVALID_FAMILY);
  EXPECT_STREQ(traction_status_name(TRACTION_BELOW_FAMILY), "below_family");
  // 31: no enumerator, but inside the range of the enum (its values fit in 5 bits).
  EXPECT_STREQ(traction_status_name(static_cast<traction_status>(31)), "unknown");
}

TEST(CInterface, SupervisorRejectsAnUnknownEstimateStatus) {
  traction_table t = committed_table();
  traction_family f;
  ASSERT_EQ(traction_family_init(&f, &t), TRACTION_OK);
  traction_supervisor_config c;
  traction_supervisor_config_default(&c);
  c.collection_time = 0.0f;
  traction_supervisor_state s;
  traction_supervisor_start(&c, &s);
  const traction_supervisor_output out =
      traction_supervisor_step(&f, &c, &s, 0.01f, 0.12f, 0.45f, 0.05f, static_cast<traction_status>(31));
  EXPECT_EQ(out.event, TRACTION_EVENT_REJECTED);
  EXPECT_EQ(out.status, TRACTION_NO_ESTIMATE);
  EXPECT_EQ(traction_supervisor_step(&f, nullptr, &s, 0.01f, 0.12f, 0.45f, 0.05f, TRACTION_OK).status,
            TRACTION_INVALID_CONFIG);
}

// A table with every term (c1, b1, d not all 0) goes through Family<float, kAllTerms>,
// the committed table through the family of its own terms (generated_terms()): each
// answers as that C++ family does, bit for bit, over a grid of operating points.
template <unsigned Terms>
void expect_as_cpp(const traction_table& t) {
  traction_family f;
  ASSERT_EQ(traction_family_init(&f, &t), TRACTION_OK);
  rt::Calibration<float> cal{};
  for (int i = 0; i < rt::kParamCount; ++i)
    for (int j = 0; j < 3; ++j) cal.sub[i][j] = t.subparameters[i][j];
  cal.n = t.curve_count;
  cal.s1 = t.slip_max;
  const auto family = rt::Family<float, Terms>::make(cal);
  ASSERT_TRUE(family.ok());
  int found = 0;
  for (int i = 0; i < 30; ++i) {
    for (int j = 0; j < 30; ++j) {
      const float slip = 0.02f + 0.015f * static_cast<float>(i), kappa = 0.02f * static_cast<float>(j);
      const traction_lookup_result c = traction_lookup(&f, slip, kappa, 0.05f);
      const rt::LookupResult<float> r = rt::lookup_curve(family, rt::OperatingPoint<float>{slip, kappa, 0.05f});
      ASSERT_EQ(static_cast<int>(c.status), static_cast<int>(r.status)) << slip << " " << kappa;
      ASSERT_EQ(std::memcmp(&c.index, &r.index, sizeof(float)), 0) << slip << " " << kappa;
      if (c.status != TRACTION_OK) continue;
      ++found;
      const traction_setpoint_result cs = traction_setpoint(&f, &c.params, 0.05f, 0.04f, 0.25f);
      const rt::SetpointResult<float> rs =
          rt::optimal_setpoint<float, Terms>(rt::SetpointInput<float>{r.params, 0.05f, 0.04f, 0.25f, cal.s1});
      ASSERT_EQ(static_cast<int>(cs.status), static_cast<int>(rs.status));
      ASSERT_EQ(std::memcmp(&cs.setpoint, &rs.setpoint, sizeof(float)), 0) << slip << " " << kappa;
    }
  }
  EXPECT_GT(found, 100);
}

TEST(CInterface, AnswersAsTheCppFamilyOfTheTablesTerms) {
  expect_as_cpp<rt::generated_terms()>(committed_table());
  traction_table linear = committed_table();
  linear.model = "two_exponential_linear";
  linear.subparameters[rt::kC1][0] = 0.05f;  // a small slow exponential
  linear.subparameters[rt::kB1][0] = 2.0f;
  linear.subparameters[rt::kD][0] += 0.02f;  // and a steeper falling line
  expect_as_cpp<rt::kAllTerms>(linear);
}

}  // namespace
