// glTF 2.0 binary output: Generate's glb and motionctl's `--format glb`, loaded back with a
// reader of the tests' own (tests/gltf/glb_reader.h) against the BVH of the same frames, and
// checked by the Khronos validator (npm gltf-validator, installed by deploy/setup.sh).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "model/data/bvh.h"
#include "model/data/kinematics.h"
#include "tests/gltf/glb_reader.h"
#include "tests/run_tool.h"
#include "tests/server/test_server.h"
#include "tests/temp_path.h"

namespace motion::test {
namespace {

std::vector<v1::Sequence> generate(TestServer& t, const v1::GenerateRequest& req, grpc::Status& status) {
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto reader = stub->Generate(&ctx, req);
  std::vector<v1::Sequence> out;
  v1::GenerateResponse msg;
  while (reader->Read(&msg))
    if (msg.has_sequence()) out.push_back(msg.sequence());
  status = reader->Finish();
  return out;
}

v1::GenerateRequest glb_request() {
  v1::GenerateRequest req;
  req.set_count(2);
  req.set_frames(45);
  req.set_rng_seed(21);
  req.set_bvh(true);
  req.set_glb(true);
  return req;
}

// The largest distance (metres) between the glb's skin joints and the BVH's joints, any frame.
double worst_joint_distance(const std::string& glb_bytes, const Motion& bvh) {
  const Glb glb = read_glb(glb_bytes);
  const auto& joints = glb.gltf.at("skins").at(0).at("joints");
  EXPECT_EQ(joints.size(), bvh.skeleton.joints.size());
  double worst = 0;
  for (int f = 0; f < bvh.frames; ++f) {
    const auto nodes = node_world_positions(glb, f);
    const std::vector<double> expected = joint_positions(bvh.skeleton, bvh.frame(f));
    for (size_t j = 0; j < joints.size(); ++j) {
      const auto& p = nodes.at(joints[j].get<int>());
      worst = std::max(worst, std::hypot(p[0] - expected[3 * j], p[1] - expected[3 * j + 1],
                                         p[2] - expected[3 * j + 2]));
    }
  }
  return worst;
}

TEST(Gltf, GeneratesGlbJointsAreTheBvhsJointsWithinAMillimetre) {
  TestServer t;
  grpc::Status status;
  const auto sequences = generate(t, glb_request(), status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(sequences.size(), 2u);
  for (const auto& s : sequences) {
    const Motion bvh = parse_bvh(s.bvh(), "sequence.bvh");
    ASSERT_EQ(bvh.frames, 45);
    const double worst = worst_joint_distance(s.glb(), bvh);
    std::printf("sequence %d: glb joints within %.2g m of the BVH's\n", s.index(), worst);
    EXPECT_LT(worst, 1e-3) << "metres";
    const Glb glb = read_glb(s.glb());
    EXPECT_NE(glb.gltf["asset"]["copyright"].get<std::string>().find("CMU"), std::string::npos);
    EXPECT_EQ(glb.gltf["asset"]["extras"]["data_sources"][0]["release"], "daz");
    EXPECT_EQ(glb.gltf["asset"]["extras"]["commercial_use"], true);
    EXPECT_EQ(glb.gltf["animations"][0]["name"], "sequence_" + std::to_string(s.index()));
  }
}

TEST(Gltf, AnInPlaceGlbInCentimetresIsStillInMetresAndMatchesItsBvh) {
  TestServer t;
  v1::GenerateRequest req = glb_request();
  req.mutable_output()->set_root_motion(v1::ROOT_MOTION_MODE_IN_PLACE);
  req.mutable_output()->set_facing_axis(v1::AXIS_POSITIVE_X);
  req.mutable_output()->set_unit(v1::LENGTH_UNIT_CENTIMETRES);
  grpc::Status status;
  const auto sequences = generate(t, req, status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  for (const auto& s : sequences) {
    const Motion bvh = parse_bvh(s.bvh(), "sequence.bvh", 0.01);
    EXPECT_LT(worst_joint_distance(s.glb(), bvh), 1e-3) << "metres";
    const Glb glb = read_glb(s.glb());
    const auto root = node_world_positions(glb, 30)[0];
    EXPECT_NEAR(root[0], 0, 1e-6);
    EXPECT_GT(root[1], 0.5) << "the hips' height in metres";
    EXPECT_NEAR(root[2], 0, 1e-6);
  }
}

TEST(Gltf, GlbNeedsChannelsAndYUp) {
  TestServer t;
  v1::GenerateRequest req = glb_request();
  req.set_bvh(false);
  req.set_format(v1::OUTPUT_FORMAT_POSITIONS);
  grpc::Status status;
  generate(t, req, status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(status.error_message(), "glb: glTF output needs format OUTPUT_FORMAT_CHANNELS");
  req = glb_request();
  req.mutable_output()->set_up_axis(v1::AXIS_POSITIVE_Z);
  generate(t, req, status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(status.error_message(), "glb: glTF is y up; leave output.up_axis unset or AXIS_POSITIVE_Y");
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The Khronos validator on a Generate glb and on motionctl's stream and generate glb files: no
// errors, no warnings. Skipped (and says why) only on a machine without node.
TEST(Gltf, TheKhronosValidatorFindsNoErrorsOrWarnings) {
  std::string out;
  if (run_tool("node", "--version", out) != 0)
    GTEST_SKIP() << "node is missing, so the Khronos glTF validator cannot run: bash deploy/setup.sh "
                    "installs npm and the validator";
  const std::string validate = std::string("node ") + MOTION_SOURCE_DIR + "/tests/gltf/validate.js ";
  TestServer t;
  struct Dir {
    std::filesystem::path p = temp_path("gltf-test");
    Dir() { std::filesystem::create_directories(p); }
    ~Dir() { std::filesystem::remove_all(p); }
    const std::filesystem::path& path() const { return p; }
  } dir;
  grpc::Status status;
  const auto sequences = generate(t, glb_request(), status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  std::ofstream(dir.path() / "generate.glb", std::ios::binary) << sequences.at(0).glb();
  const std::string ctl = MOTION_BINARY_DIR "/client/motionctl --server " + t.address();
  ASSERT_EQ(run_tool(ctl, "stream --frames 40 --rng-seed 3 --format glb --out " +
                              (dir.path() / "stream.glb").string(), out), 0) << out;
  ASSERT_EQ(run_tool(ctl, "generate --count 1 --frames 40 --format glb --root-motion in_place --out-dir " +
                              dir.path().string(), out), 0) << out;
  for (const char* name : {"generate.glb", "stream.glb", "sequence_000.glb"}) {
    const auto path = dir.path() / name;
    ASSERT_GT(read_file(path).size(), 1000u) << name;
    const int code = run_tool(validate, path.string(), out);
    ASSERT_NE(code, 2) << out;  // node is there but the validator is not: a failure, not a skip
    EXPECT_EQ(code, 0) << name << ":\n" << out;
    EXPECT_NE(out.find(" 0 errors, 0 warnings"), std::string::npos) << out;
  }
  // motionctl's stream glb is the stream's BVH, loaded back.
  ASSERT_EQ(run_tool(ctl, "stream --frames 40 --rng-seed 3 --out " + (dir.path() / "stream.bvh").string(), out), 0)
      << out;
  EXPECT_LT(worst_joint_distance(read_file(dir.path() / "stream.glb"),
                                 read_bvh((dir.path() / "stream.bvh").string())), 1e-3);
}

}  // namespace
}  // namespace motion::test
