// Retargeting on the wire (OutputSpace.target_rig): a stream onto the Mixamo preset carries the
// rig's skeleton, names and matches in its header and frames equal the library's retargeting of
// the world stream of the same seed; it composes with in-place root motion and Generate's BVH
// and glb;
// motionctl's --target-rig and --joint-map write a BVH on the rig; bad rigs get named
// INVALID_ARGUMENTs on a real channel.
#include <gtest/gtest.h>

#include <fstream>

#include "model/data/bvh.h"
#include "model/generate/retarget.h"
#include "tests/run_tool.h"
#include "tests/server/test_server.h"
#include "tests/temp_path.h"

namespace motion::test {
namespace {

constexpr int kFrames = 60;

v1::OpenSession open_on(const std::string& preset, const std::string& hierarchy = "") {
  v1::OpenSession open;
  open.set_rng_seed(5);
  open.set_max_frames(kFrames);
  if (!preset.empty()) open.mutable_output()->mutable_target_rig()->set_preset(preset);
  if (!hierarchy.empty()) open.mutable_output()->mutable_target_rig()->set_bvh_hierarchy(hierarchy);
  return open;
}

TEST(RetargetCalls, AStreamOntoTheMixamoPresetIsTheLibrarysRetargetingOfTheWorldStream) {
  TestServer t;
  const StreamResult world = run_stream(t.channel(), open_on(""));
  const StreamResult rig = run_stream(t.channel(), open_on("mixamo"));
  ASSERT_TRUE(rig.status.ok()) << rig.status.error_message();
  ASSERT_EQ(rig.frames.size(), world.frames.size());
  const Skeleton mixamo = parse_rig(RigSpec{"", "mixamo", {}});
  const v1::Skeleton& sk = rig.header.skeleton();
  ASSERT_EQ(sk.joint_names_size(), static_cast<int>(mixamo.joints.size()));
  EXPECT_EQ(sk.joint_names(0), "mixamorig:Hips");
  EXPECT_EQ(rig.header.value_names(0), "mixamorig:Hips.Xposition");
  EXPECT_EQ(rig.header.value_names_size(), mixamo.channel_count());
  EXPECT_EQ(parse_rig(RigSpec{sk.bvh_hierarchy(), "", {}}).joints.size(), mixamo.joints.size());
  std::map<std::string, std::string> matched;
  for (const auto& m : rig.header.retargeting().matches()) matched[m.rig_joint()] = m.model_joint();
  EXPECT_EQ(matched["mixamorig:LeftUpLeg"], "lThigh");
  EXPECT_EQ(matched["mixamorig:Spine2"], "chest");
  EXPECT_EQ(matched.count("mixamorig:Spine1"), 0u) << "no daz joint between abdomen and chest";
  EXPECT_FALSE(world.header.has_retargeting());

  Skeleton model;
  {
    RigSpec spec;
    spec.bvh_hierarchy = world.header.skeleton().bvh_hierarchy();
    model = parse_rig(spec);
  }
  Retarget expected(model, mixamo, {});
  EXPECT_NEAR(rig.header.retargeting().leg_scale(), expected.leg_scale(), 1e-9);
  std::vector<double> out;
  for (size_t k = 0; k < world.frames.size(); ++k) {
    const std::vector<double> in(world.frames[k].values().begin(), world.frames[k].values().end());
    expected.apply(in.data(), out);
    ASSERT_EQ(rig.frames[k].values_size(), static_cast<int>(out.size()));
    for (size_t i = 0; i < out.size(); ++i) ASSERT_NEAR(rig.frames[k].values(i), out[i], 1e-3) << k << " " << i;
  }
}

TEST(RetargetCalls, ComposesWithInPlaceRootMotionAndGeneratesBvhAndGlb) {
  TestServer t;
  v1::GenerateRequest req;
  req.set_count(2);
  req.set_frames(kFrames);
  req.set_bvh(true);
  req.set_glb(true);
  req.mutable_output()->set_root_motion(v1::ROOT_MOTION_MODE_IN_PLACE);
  req.mutable_output()->mutable_target_rig()->set_preset("mixamo");
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  grpc::ClientContext ctx;
  auto reader = stub->Generate(&ctx, req);
  v1::GenerateResponse msg;
  int sequences = 0;
  while (reader->Read(&msg)) {
    if (msg.has_header()) {
      EXPECT_GT(msg.header().retargeting().matches_size(), 15);
    }
    if (!msg.has_sequence()) continue;
    ++sequences;
    ASSERT_EQ(msg.sequence().root_motion_size(), kFrames);
    const Motion m = parse_bvh(msg.sequence().bvh(), "sequence");
    ASSERT_EQ(m.frames, kFrames);
    EXPECT_EQ(m.skeleton.joints[0].name, "mixamorig:Hips");
    for (int f = 0; f < m.frames; ++f) {
      EXPECT_NEAR(m.frame(f)[0], 0, 1e-4);
      EXPECT_NEAR(m.frame(f)[2], 0, 1e-4);
    }
    // glTF binary whose JSON chunk names the rig's joints as nodes.
    const std::string& glb = msg.sequence().glb();
    ASSERT_GT(glb.size(), 20u);
    EXPECT_EQ(glb.substr(0, 4), "glTF");
    EXPECT_NE(glb.find("\"name\":\"mixamorig:LeftUpLeg\""), std::string::npos);
  }
  const grpc::Status status = reader->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(sequences, 2);
}

TEST(RetargetCalls, MotionctlWritesABvhOnARigFileWithAJointMap) {
  TestServer t;
  std::string hierarchy = rig_preset_hierarchy("mixamo");
  for (size_t at; (at = hierarchy.find("mixamorig:Spine1")) != std::string::npos;) hierarchy.replace(at, 16, "Waist");
  const auto rig = temp_path("rig.bvh"), map = temp_path("rig.map"), bvh = temp_path("on-rig.bvh");
  std::ofstream(rig) << hierarchy;
  std::ofstream(map) << "# rig joint, model joint\nWaist chest\nmixamorig:Spine2\n";
  std::string out;
  ASSERT_EQ(run_tool(MOTION_BINARY_DIR "/client/motionctl --server " + t.address(),
                     "stream --frames 30 --rng-seed 4 --target-rig " + rig.string() + " --joint-map " + map.string() +
                         " --out " + bvh.string(), out), 0) << out;
  EXPECT_NE(out.find("Waist=chest"), std::string::npos) << out;
  EXPECT_EQ(out.find("mixamorig:Spine2="), std::string::npos) << out;
  const Motion m = read_bvh(bvh.string());
  EXPECT_EQ(m.frames, 30);
  EXPECT_GE(m.skeleton.find("Waist"), 0);
  std::filesystem::remove(rig);
  std::filesystem::remove(map);
  std::filesystem::remove(bvh);
}

TEST(RetargetCalls, BadRigsGetNamedInvalidArguments) {
  TestServer t;
  auto expect_error = [&](const v1::OpenSession& open, const std::string& start) {
    const grpc::Status s = stream_status(t.channel(), {open_request(open)});
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << start;
    EXPECT_EQ(s.error_message().rfind(start, 0), 0u) << s.error_message();
  };
  const std::string big = "HIERARCHY\nROOT Hips\n{\n" + std::string(3 << 20, ' ');
  expect_error(open_on("", big), "open.output: target_rig.bvh_hierarchy: " + std::to_string(big.size()) + " bytes");
  expect_error(open_on("robot"), "open.output: target_rig.preset: unknown preset 'robot'");
  expect_error(open_on("", "HIERARCHY\nROOT Body\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n}\n"),
               "open.output: target_rig: none of the rig's 1 joint names (Body)");
  v1::OpenSession bad_map = open_on("mixamo");
  (*bad_map.mutable_output()->mutable_target_rig()->mutable_joint_map())["mixamorig:Hips"] = "pelvis";
  expect_error(bad_map, "open.output: target_rig.joint_map['mixamorig:Hips']: the model has no joint 'pelvis'");
  v1::OpenSession features = open_on("mixamo");
  features.set_format(v1::OUTPUT_FORMAT_FEATURES);
  expect_error(features, "open.output.target_rig: the features format has no skeleton to retarget");
  v1::OpenSession empty;
  empty.mutable_output()->mutable_target_rig();
  expect_error(empty, "open.output.target_rig: needs bvh_hierarchy or preset");
}

}  // namespace
}  // namespace motion::test
