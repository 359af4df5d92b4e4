// Generate: sequences equal direct generator runs, BVH text parses, and the size cap.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <set>
#include <utility>

#include "model/data/bvh.h"
#include "tests/server/test_server.h"

namespace motion::test {
namespace {

struct GenerateResult {
  v1::GenerateHeader header;
  std::vector<v1::Sequence> sequences;
  grpc::Status status;
};

GenerateResult generate(const std::shared_ptr<grpc::Channel>& channel, const v1::GenerateRequest& req) {
  GenerateResult r;
  auto stub = v1::MotionSynthesis::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto reader = stub->Generate(&ctx, req);
  v1::GenerateResponse msg;
  while (reader->Read(&msg)) {
    if (msg.has_header()) r.header = msg.header();
    if (msg.has_sequence()) r.sequences.push_back(msg.sequence());
  }
  r.status = reader->Finish();
  return r;
}

TEST(Generate, SequencesMatchDirectRunsAndParseAsBvh) {
  TestServer t;
  v1::GenerateRequest req;
  req.set_count(3);
  req.set_frames(12);
  req.set_rng_seed(900);
  req.set_noise_scale(0.8f);
  req.set_bvh(true);
  const GenerateResult r = generate(t.channel(), req);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  EXPECT_EQ(r.header.model_version(), "v1");
  EXPECT_EQ(r.header.rng_seed(), 900u);
  ASSERT_EQ(r.sequences.size(), 3u);
  auto direct = load_native_generator(default_model_dir());
  const size_t width = direct->info().channel_names.size();
  std::set<int> indices;
  for (const auto& s : r.sequences) {
    indices.insert(s.index());
    EXPECT_EQ(s.rng_seed(), 900u + s.index());
    ASSERT_EQ(s.frames(), 12);
    ASSERT_EQ(static_cast<size_t>(s.values_size()), 12 * width);
    const auto expected = direct_frames(*direct, Seed{}, 900 + s.index(), 0.8f,
                                        direct->info().default_style, OutputFormat::kChannels, 12);
    for (int f = 0; f < 12; ++f)
      for (size_t c = 0; c < width; ++c)
        ASSERT_NEAR(s.values(static_cast<int>(f * width + c)), expected[f][c], 1e-2)
            << "sequence " << s.index() << " frame " << f << " channel " << c;
    const Motion m = parse_bvh(s.bvh(), "sequence.bvh");
    EXPECT_EQ(m.frames, 12);
    EXPECT_EQ(static_cast<size_t>(m.skeleton.channel_count()), width);
    EXPECT_NEAR(m.frame_time, 1.0 / direct->info().fps, 1e-6);
    EXPECT_NEAR(m.values[width + 5], s.values(static_cast<int>(width + 5)), 1e-3 * (1 + std::abs(m.values[width + 5])));
  }
  EXPECT_EQ(indices, (std::set<int>{0, 1, 2}));
}

// Positions and features, from a dataset seed: every sequence starts at that pose, and sequence
// i is the direct run with rng_seed + i.
TEST(Generate, PositionsAndFeaturesFromADatasetSeed) {
  TestServer t;
  auto direct = load_native_generator(default_model_dir());
  const ModelInfo& info = direct->info();
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = info.seed_trials.at(0);
  seed.frame = 10;
  for (auto [proto, format] : {std::pair{v1::OUTPUT_FORMAT_POSITIONS, OutputFormat::kPositions},
                               std::pair{v1::OUTPUT_FORMAT_FEATURES, OutputFormat::kFeatures}}) {
    v1::GenerateRequest req;
    req.set_count(2);
    req.set_frames(6);
    req.set_rng_seed(40);
    req.set_format(proto);
    req.mutable_seed()->mutable_dataset()->set_trial(seed.trial);
    req.mutable_seed()->mutable_dataset()->set_frame(seed.frame);
    const GenerateResult r = generate(t.channel(), req);
    ASSERT_TRUE(r.status.ok()) << r.status.error_message();
    EXPECT_EQ(r.header.format(), proto);
    const size_t width = static_cast<size_t>(r.header.value_names_size());
    EXPECT_EQ(width, format == OutputFormat::kPositions ? 3 * info.joint_names.size()
                                                         : info.feature_names.size());
    ASSERT_EQ(r.sequences.size(), 2u);
    for (const auto& s : r.sequences) {
      ASSERT_EQ(static_cast<size_t>(s.values_size()), 6 * width);
      const auto expected = direct_frames(*direct, seed, 40 + s.index(), 1, info.default_style, format, 6);
      double worst = 0;
      for (int f = 0; f < 6; ++f)
        for (size_t c = 0; c < width; ++c)
          worst = std::max<double>(worst, std::abs(s.values(static_cast<int>(f * width + c)) - expected[f][c]));
      EXPECT_LT(worst, 1e-5) << "sequence " << s.index();  // metres / normalised units
    }
  }
}

// count * frames exactly at max_generate_frames is served; one frame more is refused.
TEST(Generate, ExactlyAtTheSizeCap) {
  TestServer t([](server::ServerConfig& c) { c.max_generate_frames = 60; });
  v1::GenerateRequest req;
  req.set_count(3);
  req.set_frames(20);
  const GenerateResult ok = generate(t.channel(), req);
  ASSERT_TRUE(ok.status.ok()) << ok.status.error_message();
  EXPECT_EQ(ok.sequences.size(), 3u);
  req.set_frames(21);
  EXPECT_EQ(generate(t.channel(), req).status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
}

TEST(Generate, BadRequestsAreRejected) {
  TestServer t;  // max_generate_frames = 5000
  using C = grpc::StatusCode;
  struct Case {
    const char* name;
    std::function<void(v1::GenerateRequest&)> edit;
    C code;
    const char* field;
  };
  const std::vector<Case> cases = {
      {"zero count", [](auto& r) { r.set_count(0); }, C::INVALID_ARGUMENT, "count"},
      {"negative frames", [](auto& r) { r.set_frames(-3); }, C::INVALID_ARGUMENT, "frames"},
      {"over the cap", [](auto& r) { r.set_count(100); r.set_frames(1000); }, C::RESOURCE_EXHAUSTED,
       "max_generate_frames"},
      {"absurd size", [](auto& r) { r.set_count(2147483647); r.set_frames(2147483647); },
       C::RESOURCE_EXHAUSTED, "max_generate_frames"},
      {"bvh of positions", [](auto& r) { r.set_bvh(true); r.set_format(v1::OUTPUT_FORMAT_POSITIONS); },
       C::INVALID_ARGUMENT, "bvh"},
      {"unknown model", [](auto& r) { r.set_model_version("nope"); }, C::NOT_FOUND, "model_version"},
      {"unknown trial", [](auto& r) { r.mutable_seed()->mutable_dataset()->set_trial("nope"); },
       C::NOT_FOUND, "seed.dataset.trial"},
      {"NaN noise", [](auto& r) { r.set_noise_scale(std::nanf("")); }, C::INVALID_ARGUMENT, "noise_scale"},
  };
  for (const auto& c : cases) {
    v1::GenerateRequest req;
    req.set_count(2);
    req.set_frames(5);
    c.edit(req);
    const GenerateResult r = generate(t.channel(), req);
    EXPECT_EQ(r.status.error_code(), c.code) << c.name << ": " << r.status.error_message();
    EXPECT_NE(r.status.error_message().find(c.field), std::string::npos)
        << c.name << ": " << r.status.error_message();
  }
}

}  // namespace
}  // namespace motion::test
