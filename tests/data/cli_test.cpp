// The motion-data CLI end to end: convert (AMC+ASF -> BVH, BVH -> BVH resampled/mirrored),
// features CSV, and a clear error with a nonzero exit for bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>

#include "model/data/asf_amc.h"
#include "model/data/bvh.h"
#include "model/data/dataset.h"
#include "model/data/features.h"
#include "model/data/kinematics.h"
#include "model/data/text_scan.h"
#include "test_util.h"
#include "tests/run_tool.h"

namespace motion {
namespace {

const std::string kTool = MOTION_BINARY_DIR "/model/tools/motion-data";

int run(const std::string& args, std::string& output) { return test::run_tool(kTool, args, output); }

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("motion-data-cli-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

TEST_F(Cli, ConvertsAmcToBvh) {
  const std::string amc = test::kCmu + "/asfamc/07/07_05.amc", out = path("07_05.bvh");
  std::string log;
  ASSERT_EQ(run("convert " + amc + " " + out, log), 0) << log;
  const Motion direct = read_asf_amc(test::kCmu + "/asfamc/07/07.asf", amc);
  const Motion back = read_bvh(out, direct.skeleton.unit_metres);
  EXPECT_EQ(back.frames, direct.frames);
  EXPECT_LT(test::max_joint_distance(joint_positions(direct), joint_positions(back)), 1e-6);
}

TEST_F(Cli, ConvertsBvhResampledAndMirrored) {
  const std::string in = test::kCmu + "/mb/07/07_05.bvh", out = path("m.bvh");
  std::string log;
  ASSERT_EQ(run("convert " + in + " " + out + " --fps 30 --phase 1 --mirror --drop-rest-frame", log), 0) << log;
  Motion src = read_bvh(in);
  src.values.erase(src.values.begin(), src.values.begin() + src.skeleton.channel_count());
  --src.frames;
  const Motion want = mirror(resample(src, 30, 1)), got = read_bvh(out);
  ASSERT_EQ(got.frames, want.frames);
  EXPECT_NEAR(got.frame_time, 1.0 / 30, 1e-12);
  EXPECT_LT(test::max_joint_distance(joint_positions(want), joint_positions(got)), 1e-6);
}

// The frames of an mb clip at 30 fps: its motion frames after the rest frame, every
// (file fps / 30)th from the first (phase 0); for 07_05, 517 at 120 fps -> 130.
int frames_at_30_fps(const Motion& clip) {
  const int step = static_cast<int>(std::lround(clip.fps() / 30));
  return (clip.frames - 1 - 1) / step + 1;
}

TEST_F(Cli, FeaturesCsvNamesEveryChannel) {
  const std::string in = test::kCmu + "/mb/07/07_05.bvh", out = path("f.csv");
  std::string log;
  ASSERT_EQ(run("features " + in + " -o " + out, log), 0) << log;
  const std::string csv = read_file(out);
  const std::string header = csv.substr(0, csv.find('\n'));
  EXPECT_EQ(header.substr(0, 29), "frame,Hips.height,Hips.Zrotat");
  // The frame column and one per feature of the clip's skeleton; one row per frame, plus the header.
  const Motion clip = read_bvh(in);
  EXPECT_EQ(std::count(header.begin(), header.end(), ','), FeatureLayout::for_skeleton(clip.skeleton).dim());
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), frames_at_30_fps(clip) + 1);
}

// One cell per drawn frame: the clip's frames at 30 fps (130), every 10th, fit one line of cells
// (64 x 104 pixels each, 6-pixel margins).
TEST_F(Cli, PreviewDrawsEveryKthFrameOfARealClip) {
  const std::string in = test::kCmu + "/mb/07/07_05.bvh", out = path("p.png");
  const int frames = frames_at_30_fps(read_bvh(in)), cells = (frames + 9) / 10;
  std::string log;
  ASSERT_EQ(run("preview " + in + " " + out + " --every 10", log), 0) << log;
  const std::string png = read_file(out);
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  auto be32 = [&](size_t at) {
    uint32_t v = 0;
    for (size_t i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(png[at + i]);
    return v;
  };
  EXPECT_EQ(be32(16), cells * 64u + 12);  // IHDR width
  EXPECT_EQ(be32(20), 104u + 12);         // IHDR height
  EXPECT_NE(run("preview " + in + " " + out + " --start 500", log), 0);
  EXPECT_NE(log.find("--start 500 is past its last frame (" + std::to_string(frames) + " frames)"), std::string::npos)
      << log;
}

TEST_F(Cli, BadInputFailsWithTheFileAndLine) {
  const std::string bad = path("bad.bvh");
  std::FILE* f = std::fopen(bad.c_str(), "w");
  std::fputs("HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0\n", f);
  std::fclose(f);
  std::string log;
  EXPECT_EQ(run("features " + bad, log), 2);
  EXPECT_NE(log.find("bad.bvh:9: frame time must be positive"), std::string::npos) << log;
  EXPECT_EQ(run("convert /nonexistent.bvh " + path("x.bvh"), log), 3);
  EXPECT_NE(log.find("/nonexistent.bvh: cannot open file"), std::string::npos) << log;
}

TEST_F(Cli, InspectPrintsLabelsSkeletonsAndTheDataset) {
  std::string log;
  ASSERT_EQ(run("inspect " + test::kCmu, log), 0) << log;
  // Counts from index.tsv (the data grows); the default dataset is mb walk + run, 20% of each in test.
  const int walks = test::raw_index_count(5, "walk", "mb"), runs = test::raw_index_count(5, "run", "mb");
  const long train = walks + runs - std::lround(0.2 * walks) - std::lround(0.2 * runs);
  for (const std::string& want : {"mb\\s+walk\\s+" + std::to_string(walks) + "\\b", std::string("daz\\s+43 joints"),
                                  std::string("paper: 206 walk/run clips, 257,633 poses"),
                                  "train\\s+" + std::to_string(train) + "\\b", std::string("valid\\.\\s+0\\b")})
    EXPECT_TRUE(std::regex_search(log, std::regex(want))) << want << "\n" << log;
}

TEST_F(Cli, InspectsTheBandaiRootAsItsOwnRelease) {
  std::string log;
  ASSERT_EQ(run("inspect " + test::kBandai, log), 0) << log;
  const auto count = [](const std::string& label) { return test::raw_index_count(5, label, "bandai", test::kBandai); };
  const int walks = count("walk"), runs = count("run");
  const long train = walks + runs - std::lround(0.2 * walks) - std::lround(0.2 * runs);
  for (const std::string& want : {"bandai\\s+walk\\s+" + std::to_string(walks) + "\\b",
                                  "bandai\\s+walk-turn-left\\s+" + std::to_string(count("walk-turn-left")) + "\\b",
                                  std::string("Styles of bandai \\(takes\\): active \\d+, .*elderly \\d+"),
                                  std::string("bandai\\s+21 joints.*root Hips \\(pos XYZ rot ZXY\\)"),
                                  std::string("Dataset: release bandai, labels walk\\+run"),
                                  "train\\s+" + std::to_string(train) + "\\b"})
    EXPECT_TRUE(std::regex_search(log, std::regex(want))) << want << "\n" << log;
}

}  // namespace
}  // namespace motion
