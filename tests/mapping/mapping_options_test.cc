#include "mapping/mapping_options.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "common/options_error.h"
#include "mapping/temporal_map.h"

namespace ratem::mapping {
namespace {

// Expects Validate to reject the options with a message naming `parameter`.
void ExpectRejected(const std::function<void(MappingOptions&, FusionOptions&)>& change,
                    const std::string& parameter) {
  MappingOptions m;
  FusionOptions f;
  change(m, f);
  try {
    Validate(m, f);
    ADD_FAILURE() << "accepted an invalid " << parameter;
  } catch (const OptionsError& e) {
    EXPECT_EQ(e.parameter(), parameter) << e.what();
    EXPECT_NE(std::string(e.what()).find(parameter), std::string::npos) << e.what();
  }
  EXPECT_THROW(TemporalMap(m, f), OptionsError);
}

TEST(MappingOptionsTest, DefaultsAreValid) {
  EXPECT_NO_THROW(Validate({}, {}));
}

TEST(MappingOptionsTest, PhiAndItsInverse) {
  EXPECT_DOUBLE_EQ(Phi(0.0), 0.0);
  EXPECT_NEAR(PhiInverse(Phi(1.7)), 1.7, 1e-12);
}

TEST(MappingOptionsTest, RejectsEachInvalidParameterByName) {
  ExpectRejected([](auto& m, auto&) { m.c_a = 1.0; }, "mapping.c_a");
  ExpectRejected([](auto& m, auto&) { m.epsilon = 0.0; }, "mapping.epsilon");
  ExpectRejected([](auto& m, auto&) { m.alpha_high = 1.0; }, "mapping.alpha_high");
  ExpectRejected([](auto& m, auto&) { m.alpha_low = 0.9; }, "mapping.alpha_low");
  // alpha_low must exceed the self-activation phi(c_a epsilon) = 0.0296.
  ExpectRejected([](auto& m, auto&) { m.alpha_low = 0.02; }, "mapping.alpha_low");
  ExpectRejected([](auto& m, auto&) { m.lambda0 = 0.0; }, "mapping.lambda0");
  ExpectRejected([](auto& m, auto&) { m.c_lambda = 1.5; }, "mapping.c_lambda");
  ExpectRejected([](auto& m, auto&) { m.lambda_min = 0.9; }, "mapping.lambda_min");
  ExpectRejected([](auto& m, auto&) { m.c_d = -0.1; }, "mapping.c_d");
  ExpectRejected([](auto& m, auto&) { m.t_pmax_s = 0.0; }, "mapping.t_pmax_s");
  ExpectRejected([](auto& m, auto&) { m.c_t = 2.0; }, "mapping.c_t");
  ExpectRejected([](auto& m, auto&) { m.sigma0_factor = -1.0; }, "mapping.sigma0_factor");
  ExpectRejected([](auto&, auto& f) { f.c_m = 0.0; }, "fusion.c_m");
  ExpectRejected([](auto&, auto& f) { f.c_l = -0.1; }, "fusion.c_l");
}

TEST(MappingOptionsTest, CrossEdgeLimitFollowsE14) {
  MappingOptions m;
  FusionOptions f;
  const double limit = PhiInverse(m.alpha_high) / m.c_a - m.epsilon;  // 0.526 for the defaults
  f.c_l = limit * 0.99;
  EXPECT_NO_THROW(Validate(m, f));
  ExpectRejected([&](auto&, auto& ff) { ff.c_l = limit * 1.01; }, "fusion.c_l");
  // A larger c_a tightens the limit.
  ExpectRejected(
      [](auto& mm, auto& ff) {
        mm.c_a = 6.0;
        mm.alpha_low = 0.1;  // above phi(6 * 0.01)
        ff.c_l = 0.3;        // the limit is now 0.258
      },
      "fusion.c_l");
}

}  // namespace
}  // namespace ratem::mapping
