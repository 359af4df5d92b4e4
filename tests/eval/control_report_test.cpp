// motion-eval control (model/eval/control_report.h): one row per turn and per speed, the speeds
// spread over the model's own range, and refusals that name what is wrong. What the numbers are
// for a trained model is in docs/MODEL.md "Control"; a 3-step model only follows commands a
// little.
#include <gtest/gtest.h>

#include "../runtime/native_fixtures.h"
#include "model/data/error.h"
#include "model/eval/control_report.h"
#include "model/runtime/native_generator.h"

namespace motion::eval {
namespace {

TEST(ControlReport, OneRowPerCommandOverTheModelsRange) {
  const auto g = load_native_generator(testing::tiny_model("adain", "transition", true, true));
  ControlReportConfig c;
  c.label = g->info().seed_trial_labels.front();
  c.sessions = 3;
  c.settle_s = 2;
  c.hold_s = 4;
  const nlohmann::json r = control_report(*g, c);
  ASSERT_EQ(r.at("turns").size(), c.turns_deg.size());
  ASSERT_EQ(r.at("speeds").size(), c.speed_fractions.size());
  const ControlRange& range = *g->info().control;
  for (size_t i = 0; i < c.speed_fractions.size(); ++i)
    EXPECT_NEAR(r["speeds"][i]["command_mps"].get<double>(),
                range.speed_min + c.speed_fractions[i] * (range.speed_max - range.speed_min), 1e-9);
  for (const auto& t : r.at("turns")) {
    EXPECT_GE(t.at("within_10deg_at_2_5s").get<double>(), 0);
    EXPECT_LE(t.at("within_10deg_at_2_5s").get<double>(), 1);
    EXPECT_GE(t["steady_error_deg"]["median"].get<double>(), 0);
  }
  EXPECT_NE(control_report_markdown(r).find("| +90 |"), std::string::npos);
}

TEST(ControlReport, RefusesAModelWithoutControlAndALabelWithoutSeeds) {
  ControlReportConfig c;
  auto expect_refused = [&](const Generator& g, const std::string& why) {
    try {
      control_report(g, c);
      FAIL() << "expected: " << why;
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  expect_refused(*load_native_generator(testing::tiny_model("adain")), "takes no control");
  c.label = "swim";
  expect_refused(*load_native_generator(testing::tiny_model("adain", "transition", true, true)),
                 "no seed trial labelled 'swim'");
  c.label = "walk";
  c.hold_s = 1;
  expect_refused(*load_native_generator(testing::tiny_model("adain", "transition", true, true)),
                 "hold_s must be in [3, 600]");
}

}  // namespace
}  // namespace motion::eval
