// fold_translation_channels (bvh.h) on small rigs: a moving joint translation refused naming file,
// joint and frame; a moving, turning root composed into its joint with FK kept; a root with two
// joints below it refused.
#include <gtest/gtest.h>

#include "model/data/bvh.h"
#include "model/data/error.h"
#include "test_util.h"

namespace motion {
namespace {

TEST(TranslationChannels, AJointWhoseTranslationMovesIsRefusedNamingFileJointAndFrame) {
  const std::string still = "0 0 0 0 0 0  0 90 0 80 2 -1  0 -40 0 5 0 0  0 -45 0 -10 0 0";
  const std::string text =
      test::six_channel_bvh({still, still, "0 0 0 0 0 0  1 90 2 80 2 -1  0 -40 0 5 0 0  0 -45.5 0 -10 0 0"});
  try {
    fold_translation_channels(parse_bvh(text, "stretch.bvh"), "stretch.bvh");
    ADD_FAILURE() << "a moving Shin translation was folded away";
  } catch (const ParseError& e) {
    const std::string msg = e.what();
    for (const char* want : {"stretch.bvh", "joint Shin", "frame 3", "0.005 m"})
      EXPECT_NE(msg.find(want), std::string::npos) << want << " in: " << msg;
  }
  // Within the tolerance (1e-5 m = 1e-3 cm) the translation is a bone: frame 1's becomes the offset.
  const Motion m = fold_translation_channels(
      parse_bvh(test::six_channel_bvh({still, "0 0 0 0 0 0  1 90 2 80 2 -1  0 -40 0 5 0 0  0 -45.0004 0 -10 0 0"}), "ok.bvh"),
      "ok.bvh");
  EXPECT_EQ(m.skeleton.joints[2].offset[1], -45);
}

TEST(TranslationChannels, AMovingTurningRootIsComposedIntoItsJoint) {
  const Motion raw = parse_bvh(test::six_channel_bvh({"0 0 0 0 0 0  1 90 2 80 2 -1  0 -40 0 5 0 0  0 -45 0 -10 0 0",
                                                      "10 0 -5 30 -20 45  1.5 91 2 85 3 -2  0 -40 0 6 1 0  0 -45 0 -20 0 0",
                                                      "20 0 -10 0 0 0  2 90 2 80 2 -1  0 -40 0 5 0 0  0 -45 0 -10 0 0"}),
                               "turn.bvh");
  const Motion m = fold_translation_channels(raw, "turn.bvh");
  ASSERT_EQ(m.skeleton.joints.size(), 3u);
  EXPECT_EQ(m.skeleton.joints[0].parent, -1);
  EXPECT_EQ(m.skeleton.joints[0].offset, (Vec3{0, 0, 0}));
  EXPECT_LT(test::fk_distance_by_name(raw, m), 1e-12);
  // A frame where the root only translates keeps Hips' own angles exactly.
  EXPECT_EQ(m.frame(2)[3], 80);
  EXPECT_EQ(m.frame(2)[0], 22);
}

TEST(TranslationChannels, ARootWithoutExactlyOneJointBelowIsRefused) {
  std::string text = test::six_channel_bvh({"0 0 0 0 0 0  1 90 2 80 2 -1  0 -40 0 5 0 0  0 -45 0 -10 0 0 0 0 0 0 0 0"});
  const std::string second = "  JOINT Tail\n  {\n    OFFSET 0 0 -10\n    CHANNELS 6 Xposition Yposition Zposition "
                             "Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 0 -5\n    }\n  }\n}\nMOTION";
  text.replace(text.find("}\nMOTION"), 8, second);
  try {
    fold_translation_channels(parse_bvh(text, "two.bvh"), "two.bvh");
    ADD_FAILURE() << "a root with two joints below it was dropped";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("two.bvh: root joint_Root has 2 joints below it"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace motion
