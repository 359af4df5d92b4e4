// motion-eval control (model/eval/control_report.h): one row per turn and per speed, the speeds
// spread over the model's own range, and refusals that name what is wrong. What the numbers are
// for a trained model is in docs/MODEL.md "Control"; a 3-step model only follows commands a
// little.
#include <gtest/gtest.h>

#include <cmath>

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

// The heading bar for one turn of a report: the facing within 10 degrees of the command
// within `seconds` (median session; and 75% of them by 2.5 s for a 90-degree turn), overshoot
// <= 15 degrees and steady error <= 5 degrees in every session. A session that never gets there
// reports no time (null), which fails.
bool meets_heading_bar(const nlohmann::json& report, double turn, double seconds) {
  for (const auto& t : report.at("turns")) {
    if (t.at("turn_deg").get<double>() != turn) continue;
    const auto& time = t["time_to_10deg_s"]["median"];
    return time.is_number() && time.get<double>() <= seconds &&
           (std::abs(turn) != 90 || t["within_10deg_at_2_5s"].get<double>() >= 0.75) &&
           t["overshoot_deg"]["worst"].get<double>() <= 15 && t["steady_error_deg"]["worst"].get<double>() <= 5;
  }
  ADD_FAILURE() << "no " << turn << "-degree turn in the report";
  return false;
}

// The path bar (issue 43), on the median session: the root within 0.3 m of the path on average,
// and at the last waypoint within 10% of the path's length over its speed.
bool meets_path_bar(const nlohmann::json& report) {
  const auto& p = report.at("path");
  const auto& distance = p["mean_distance_m"]["median"];
  const auto& error = p["arrival_error"]["median"];
  return distance.is_number() && distance.get<double>() <= 0.3 && error.is_number() && error.get<double>() <= 0.1;
}

// The quick control gate (issue 43): the shipped Bandai-Namco model meets the heading bar on 90
// degrees either way and the path bar (4 waypoints, 21.5 m: median 0.23 m off, 5% late); the
// 3-step tiny control model, which barely follows, does not. Its 180-degree turn reaches 10
// degrees within 4 s (median 3.1 s) but one session settles 5.5 degrees off, beyond the bar's 5
// (docs/MODEL.md "Control"), so only its time is held here.
TEST(ControlReport, TheBandaiModelMeetsTheHeadingAndPathBarsAndABarelyTrainedOneDoesNot) {
  const ControlReportConfig c;
  const nlohmann::json shipped =
      control_report(*load_native_generator(std::string(MOTION_SOURCE_DIR) + "/models/bandai"), c);
  EXPECT_TRUE(meets_heading_bar(shipped, 90, 2.5)) << shipped["turns"].dump(1);
  EXPECT_TRUE(meets_heading_bar(shipped, -90, 2.5)) << shipped["turns"].dump(1);
  for (const auto& t : shipped.at("turns")) {
    if (t.at("turn_deg").get<double>() == 180) {
      EXPECT_LE(t["time_to_10deg_s"]["median"].get<double>(), 4);
    }
  }
  EXPECT_TRUE(meets_path_bar(shipped)) << shipped["path"].dump(1);
  ControlReportConfig tiny_config = c;
  tiny_config.sessions = 3;
  const auto tiny = load_native_generator(testing::tiny_model("adain", "transition", true, true));
  tiny_config.label = tiny->info().seed_trial_labels.front();
  const nlohmann::json barely = control_report(*tiny, tiny_config);
  EXPECT_FALSE(meets_heading_bar(barely, 90, 2.5)) << barely["turns"].dump(1);
  EXPECT_FALSE(meets_path_bar(barely)) << barely["path"].dump(1);
}

}  // namespace
}  // namespace motion::eval
