// A rig or joint map retargeting cannot use gets an InvalidArgument naming what is wrong and
// where: unknown joint names, no legs, a bad map entry, an oversized or malformed hierarchy.
#include <gtest/gtest.h>

#include "model/data/error.h"
#include "tests/retarget/test_rigs.h"

namespace motion::test {
namespace {

const Skeleton& model() {
  static const Skeleton sk = model_skeleton();
  return sk;
}

std::string error_of(const RigSpec& spec) {
  try {
    Retarget(model(), parse_rig(spec), spec.joint_map);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "(no error)";
}

std::string chain(const std::vector<std::string>& names) {
  std::string text = "HIERARCHY\n";
  for (size_t i = 0; i < names.size(); ++i)
    text += (i ? "JOINT " : "ROOT ") + names[i] + "\n{\nOFFSET 0 10 0\nCHANNELS " +
            (i ? "3" : "6 Xposition Yposition Zposition") + " Zrotation Xrotation Yrotation\n";
  text += "End Site\n{\nOFFSET 0 5 0\n}\n";
  for (size_t i = 0; i < names.size(); ++i) text += "}\n";
  return text;
}

RigSpec mixamo(std::map<std::string, std::string> map = {}) { return RigSpec{"", "mixamo", std::move(map)}; }

TEST(RigErrors, NamesNoConventionKnows) {
  EXPECT_EQ(error_of({chain({"Body", "Torso", "Cranium"}), "", {}}),
            "target_rig: none of the rig's 3 joint names (Body, Torso, Cranium) is one the name tables know "
            "(Mixamo, Unreal mannequin, CMU mb and daz, Bandai-Namco); name its joints in joint_map");
}

TEST(RigErrors, ARigWithoutLegs) {
  const std::string e = error_of({chain({"Hips", "Spine", "Neck", "Head"}), "", {}});
  EXPECT_NE(e.find("no rig joint takes the model's left thigh lThigh"), std::string::npos) << e;
  EXPECT_NE(e.find("LeftUpLeg"), std::string::npos) << e;
}

TEST(RigErrors, ABadJointMap) {
  EXPECT_EQ(error_of(mixamo({{"mixamorig:Tail", "hip"}})), "target_rig.joint_map: the rig has no joint 'mixamorig:Tail'");
  const std::string e = error_of(mixamo({{"mixamorig:Spine1", "spine7"}}));
  EXPECT_EQ(e.rfind("target_rig.joint_map['mixamorig:Spine1']: the model has no joint 'spine7' (its joints: hip, abdomen,", 0), 0u) << e;
  EXPECT_EQ(error_of(mixamo({{"mixamorig:Spine1", "abdomen"}})),
            "target_rig: rig joints mixamorig:Spine and mixamorig:Spine1 both take the model's joint abdomen");
  // Unmatching a leg joint through the map leaves a rig without that leg.
  EXPECT_NE(error_of(mixamo({{"mixamorig:RightLeg", ""}})).find("right shin rShin"), std::string::npos);
}

TEST(RigErrors, AHierarchyOfThreeMegabytesIsRefusedUnread) {
  const std::string big = "HIERARCHY\nROOT Hips\n{\n" + std::string(3 << 20, ' ');
  EXPECT_EQ(error_of({big, "", {}}),
            "target_rig.bvh_hierarchy: " + std::to_string(big.size()) + " bytes, more than the 262144 a rig may have");
}

TEST(RigErrors, MalformedTextAndSpecs) {
  EXPECT_NE(error_of({"HIERARCHY\nROOT Hips\n{\nOFFSET 0 x 0\n", "", {}}).find("target_rig.bvh_hierarchy:"),
            std::string::npos);
  EXPECT_EQ(error_of({"", "robot", {}}), "target_rig.preset: unknown preset 'robot' (known: mixamo)");
  EXPECT_EQ(error_of({chain({"Hips"}), "mixamo", {}}), "target_rig: give bvh_hierarchy or preset, not both");
  // A matched joint the motion cannot be written on.
  std::string text = rig_preset_hierarchy("mixamo");
  const std::string three = "CHANNELS 3 Zrotation Xrotation Yrotation";
  text.replace(text.find(three, text.find("mixamorig:Spine2")), three.size(), "CHANNELS 1 Zrotation");
  const std::string e = error_of({text, "", {}});
  EXPECT_NE(e.find("mixamorig:Spine2 (the model's chest) needs three rotation channels"), std::string::npos) << e;
}

}  // namespace
}  // namespace motion::test
