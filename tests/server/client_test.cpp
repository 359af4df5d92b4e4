// motionctl's pieces: seed specs, format and style names, and the BVH text it writes (read back
// with the project's BVH reader against the shipped model's hierarchy).
#include <gtest/gtest.h>

#include <stdexcept>

#include "client/bvh_text.h"
#include "client/seed_spec.h"
#include "model/data/bvh.h"
#include "model/runtime/native_generator.h"
#include "tests/server/test_server.h"

namespace motion::client {
namespace {

TEST(SeedSpec, RandomTrialAndFrame) {
  EXPECT_TRUE(parse_seed("").has_random());
  EXPECT_TRUE(parse_seed("random").has_random());
  const v1::Seed trial = parse_seed("02_01");
  ASSERT_TRUE(trial.has_dataset());
  EXPECT_EQ(trial.dataset().trial(), "02_01");
  EXPECT_EQ(trial.dataset().frame(), 0);
  const v1::Seed framed = parse_seed("02_01:40");
  EXPECT_EQ(framed.dataset().trial(), "02_01");
  EXPECT_EQ(framed.dataset().frame(), 40);
  for (const char* bad : {":4", "02_01:", "02_01:-1", "02_01:4x", "02_01:99999999999"}) {
    try {
      parse_seed(bad);
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
  }
}

TEST(SeedSpec, FormatAndStyleNames) {
  EXPECT_EQ(parse_format("channels"), v1::OUTPUT_FORMAT_CHANNELS);
  EXPECT_EQ(parse_format("positions"), v1::OUTPUT_FORMAT_POSITIONS);
  EXPECT_EQ(parse_format("features"), v1::OUTPUT_FORMAT_FEATURES);
  EXPECT_THROW(parse_format("bogus"), std::invalid_argument);
  EXPECT_EQ(parse_style(""), v1::STYLE_MODE_UNSPECIFIED);
  EXPECT_EQ(parse_style("ones"), v1::STYLE_MODE_ONES);
  EXPECT_EQ(parse_style("current"), v1::STYLE_MODE_CURRENT);
  EXPECT_THROW(parse_style("loud"), std::invalid_argument);
}

TEST(BvhText, ReadsBackWithTheSameFramesAndValues) {
  const auto generator = load_native_generator(test::default_model_dir());
  const ModelInfo& info = generator->info();
  const int channels = static_cast<int>(info.channel_names.size());
  std::vector<float> values;
  for (const auto& frame : test::direct_frames(*generator, Seed{}, 9, 1, info.default_style,
                                               OutputFormat::kChannels, 4))
    values.insert(values.end(), frame.begin(), frame.end());
  const Motion m = parse_bvh(bvh_text(info.bvh_hierarchy, channels, values, info.fps), "t.bvh");
  EXPECT_EQ(m.frames, 4);
  EXPECT_EQ(m.skeleton.channel_count(), channels);
  EXPECT_NEAR(m.frame_time, 1 / info.fps, 1e-7);
  ASSERT_EQ(m.values.size(), values.size());
  for (size_t i = 0; i < values.size(); ++i)  // six significant digits
    EXPECT_NEAR(m.values[i], values[i], 1e-5 * (1 + std::abs(values[i]))) << i;
  EXPECT_THROW(bvh_text(info.bvh_hierarchy, channels, {1, 2, 3}, info.fps), std::invalid_argument);
  EXPECT_THROW(bvh_text(info.bvh_hierarchy, channels, values, 0), std::invalid_argument);
}

}  // namespace
}  // namespace motion::client
