// Every bad-input case of issue 9: a ParseError naming the file, the line and the problem.
#include <gtest/gtest.h>

#include <functional>

#include "model/data/asf_amc.h"
#include "model/data/bvh.h"
#include "model/data/error.h"
#include "model/data/text_scan.h"
#include "test_util.h"

namespace motion {
namespace {

// Runs `parse` and checks the error text holds "where" (file:line:) and "what".
void expect_error(const std::function<void()>& parse, const std::string& where, const std::string& what) {
  try {
    parse();
    ADD_FAILURE() << "no error; expected " << where << " " << what;
  } catch (const ParseError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(where), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
  }
}

void bad_bvh(const std::string& text, const std::string& where, const std::string& what) {
  expect_error([&] { parse_bvh(text, "bad.bvh"); }, "bad.bvh:" + where + ":", what);
}

std::string tiny() { return test::kTinyBvh; }

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const size_t i = s.find(from);
  EXPECT_NE(i, std::string::npos) << from;
  return s.replace(i, from.size(), to);
}

TEST(BadBvh, EmptyFile) {
  bad_bvh("", "1", "empty file");
  bad_bvh(" \n\t\n", "1", "empty file");
}

TEST(BadBvh, BinaryFile) {
  std::string bin = "HIERARCHY\nROOT a\n";
  bin += std::string("\x7f" "ELF\x02\x01\x01\0\0\0", 10);
  bad_bvh(bin, "3", "binary data");
}

TEST(BadBvh, Truncated) {
  const std::string t = tiny();
  bad_bvh(t.substr(0, t.find("JOINT RightLeg")), "15", "unexpected end of file");
  // Cut in the middle of the frame data: the last line is short.
  bad_bvh(t.substr(0, t.size() - 10), "29", "frame 2 has 9 values, the channels need 12");
  // Cut after a whole frame: fewer frames than Frames: says.
  bad_bvh(t.substr(0, t.find("+1.5")), "28", "truncated: 'Frames: 2' but the file holds 1 frames");
}

TEST(BadBvh, MissingMotionSection) { bad_bvh(tiny().substr(0, tiny().find("MOTION")), "24", "missing MOTION section"); }

TEST(BadBvh, ChannelCountNotMatchingTheValues) {
  bad_bvh(replace(tiny(), "90 0 0 0 0 0\n", "90 0 0 0 0 0 7\n"), "28", "frame 1 has more than the 12 values");
  bad_bvh(replace(tiny(), "CHANNELS 3 Zrotation Xrotation Yrotation\n    End", "CHANNELS 4 Zrotation Xrotation Yrotation\n    End"),
          "10", "unknown channel 'End'");
}

TEST(BadBvh, NonNumbers) {
  bad_bvh(replace(tiny(), "90 0 0 0 0 0\n", "90 0 abc 0 0 0\n"), "28", "frame 1: 'abc' is not a number");
  bad_bvh(replace(tiny(), "OFFSET 1 0 0", "OFFSET 1 x 0"), "8", "expected an OFFSET y value, got 'x'");
  bad_bvh(replace(tiny(), "Frames:\t2", "Frames:\ttwo"), "26", "bad frame count 'two'");
  bad_bvh(replace(tiny(), "90 0 0 0 0 0\n", "90 0 1.5.2 0 0 0\n"), "28", "'1.5.2' is not a number");
}

TEST(BadBvh, NanAndInf) {
  bad_bvh(replace(tiny(), "90 0 0 0 0 0\n", "90 0 nan 0 0 0\n"), "28", "non-finite value 'nan'");
  bad_bvh(replace(tiny(), "90 0 0 0 0 0\n", "90 0 inf 0 0 0\n"), "28", "non-finite value 'inf'");
  bad_bvh(replace(tiny(), "90 0 0 0 0 0\n", "90 0 -Infinity 0 0 0\n"), "28", "non-finite value '-Infinity'");
  bad_bvh(replace(tiny(), "90 0 0 0 0 0\n", "90 0 1e999 0 0 0\n"), "28", "'1e999' is not a number");
  bad_bvh(replace(tiny(), "OFFSET 1 0 0", "OFFSET 1 nan 0"), "8", "got 'nan'");
}

TEST(BadBvh, ZeroOrNegativeFrameTime) {
  bad_bvh(replace(tiny(), ".0083333", "0"), "27", "frame time must be positive");
  bad_bvh(replace(tiny(), ".0083333", "-0.01"), "27", "frame time must be positive");
}

TEST(BadBvh, FramesFarLargerThanTheDataAllocatesNothingGiant) {
  // 900 million frames x 12 channels would be 86 GB; the reader reserves by the text's size.
  bad_bvh(replace(tiny(), "Frames:\t2", "Frames:\t900000000"), "29", "truncated: 'Frames: 900000000' but the file holds 2 frames");
  bad_bvh(replace(tiny(), "Frames:\t2", "Frames:\t99999999999999999999"), "26", "bad frame count");
  bad_bvh(replace(tiny(), "Frames:\t2", "Frames:\t-3"), "26", "bad frame count '-3'");
  bad_bvh(replace(tiny(), "Frames:\t2", "Frames:\t1"), "29", "more frame lines than 'Frames: 1'");
}

TEST(BadBvh, DuplicateJointNames) {
  bad_bvh(replace(tiny(), "JOINT RightLeg", "JOINT LeftLeg"), "15", "duplicate joint name 'LeftLeg'");
}

TEST(BadBvh, UnbalancedBraces) {
  // A missing '}' reaches MOTION inside the hierarchy; an extra one follows the closed root.
  bad_bvh(replace(tiny(), "    }\n  }\n}\nMOTION", "    }\n  }\nMOTION"), "24", "unbalanced braces");
  bad_bvh(replace(tiny(), "}\nMOTION", "}\n}\nMOTION"), "25", "unbalanced braces");
  bad_bvh(replace(tiny(), "JOINT LeftLeg\n  {", "JOINT LeftLeg\n"), "8", "expected '{' after joint LeftLeg");
}

TEST(BadBvh, StructureErrors) {
  bad_bvh("MOTION\nFrames: 1\n", "1", "expected HIERARCHY, got 'MOTION'");
  bad_bvh(replace(tiny(), "CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 9 Zrotation"), "9", "bad channel count '9'");
  bad_bvh(replace(tiny(), "Zrotation Xrotation Yrotation", "Zrotation Zrotation Yrotation"), "9", "channel Zrotation repeated");
  bad_bvh(replace(tiny(), "ROOT Hips", "ROOT Hips\nROOT X"), "3", "expected '{' after joint Hips");
}

// ASF / AMC.
const std::string kAsf =
    ":version 1.10\n:name t\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n"
    ":root\n   order TX TY TZ RX RY RZ\n   axis XYZ\n   position 0 0 0\n   orientation 0 0 0\n"
    ":bonedata\n  begin\n     id 1\n     name lfemur\n     direction 0 -1 0\n     length 7\n     axis 0 0 20  XYZ\n"
    "    dof rx ry rz\n    limits (-160.0 20.0)\n           (-70.0 70.0)\n           (-60.0 70.0)\n  end\n"
    "  begin\n     id 2\n     name ltibia\n     direction 0 -1 0\n     length 7\n     axis 0 0 20 XYZ\n"
    "    dof rx\n    limits (-10.0 170.0)\n  end\n"
    ":hierarchy\n  begin\n    root lfemur\n    lfemur ltibia\n  end\n";
const std::string kAmc = ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 4 5 6\nlfemur 10 20 30\nltibia 40\n"
                         "2\nroot 1 2 3 4 5 6\nlfemur 10 20 30\nltibia 45\n";

void bad_amc(const std::string& amc, const std::string& where, const std::string& what) {
  expect_error([&] { parse_asf_amc(kAsf, "t.asf", amc, "t.amc"); }, "t.amc:" + where + ":", what);
}
void bad_asf(const std::string& asf, const std::string& where, const std::string& what) {
  expect_error([&] { parse_asf_amc(asf, "t.asf", kAmc, "t.amc"); }, "t.asf:" + where + ":", what);
}

TEST(BadAmc, TheReferenceFilesParse) {
  const Motion m = parse_asf_amc(kAsf, "t.asf", kAmc, "t.amc");
  EXPECT_EQ(m.frames, 2);
  EXPECT_EQ(m.skeleton.joints.size(), 3u);
}

TEST(BadAmc, UnknownBone) { bad_amc(replace(kAmc, "ltibia 45", "lknee 45"), "10", "unknown bone 'lknee' in frame 2"); }

TEST(BadAmc, DofCountNotMatchingTheBone) {
  bad_amc(replace(kAmc, "ltibia 45", "ltibia 45 3"), "10", "'ltibia' has 2 values, its dofs need 1");
  bad_amc(replace(kAmc, "lfemur 10 20 30\nltibia 40", "lfemur 10 20\nltibia 40"), "5", "'lfemur' has 2 values, its dofs need 3");
}

TEST(BadAmc, MissingBoneNonNumbersAndOrder) {
  bad_amc(replace(kAmc, "lfemur 10 20 30\nltibia 45\n", "lfemur 10 20 30\n"), "7", "frame 2 has no values for bone 'ltibia'");
  bad_amc(replace(kAmc, "ltibia 45", "ltibia inf"), "10", "'inf' is not a finite number");
  bad_amc(replace(kAmc, "2\nroot", "5\nroot"), "7", "frame number 5 does not follow 1");
  bad_amc(replace(kAmc, "1\nroot", "root"), "3", "bone values before the first frame number");
  bad_amc("", "1", "empty file");
  bad_amc(std::string("\0\0\0", 3), "1", "binary data");
}

TEST(BadAmc, FramesOnAHugeSkeletonAllocateNothingGiant) {
  // 999 bones without dofs (3 channels each, like the ASF's lhipjoint) and 20,000 root-only
  // frames: 480 MB of values from a 340 KB file. The reader stops at 4 values per byte of AMC.
  std::string asf = ":units\n length 1\n:root\n order TX TY TZ RX RY RZ\n axis XYZ\n:bonedata\n";
  std::string hierarchy = ":hierarchy\n begin\n root";
  for (int b = 0; b < 999; ++b) {
    asf += " begin\n name b" + std::to_string(b) + "\n direction 0 1 0\n length 1\n end\n";
    hierarchy += " b" + std::to_string(b);
  }
  asf += hierarchy + "\n end\n";
  std::string amc;
  for (int f = 1; f <= 20000; ++f) amc += std::to_string(f) + "\nroot 0 0 0 0 0 0\n";
  expect_error([&] { parse_asf_amc(asf, "big.asf", amc, "big.amc"); }, "big.amc:", "beyond 4 values per byte");
}

TEST(BadAsf, Errors) {
  bad_asf(replace(kAsf, "name ltibia", "name lfemur"), "24", "duplicate bone name 'lfemur'");
  bad_asf(replace(kAsf, "    limits (-10.0 170.0)\n", "    limits (-10.0 170.0) (0 1)\n"), "32", "1 dofs but 2 limits");
  bad_asf(replace(kAsf, "lfemur ltibia", "lfemur lknee"), "36", "unknown bone 'lknee' in the hierarchy");
  bad_asf(replace(kAsf, "    lfemur ltibia\n", ""), "36", "bone 'ltibia' is not connected to the root");
  bad_asf(replace(kAsf, "length 7\n     axis 0 0 20 XYZ", "length seven\n     axis 0 0 20 XYZ"), "28", "'seven' is not a finite number");
  bad_asf(replace(kAsf, "  end\n:hierarchy", ":hierarchy"), "32", "new section :hierarchy inside a bone");
  bad_asf(replace(kAsf, "dof rx\n", "dof rx tx\n"), "30", "dof 'tx' is not supported");
  bad_asf(replace(kAsf, "axis 0 0 20 XYZ", "axis 0 0 20 XYQ"), "29", "axis order must be a permutation of XYZ");
  bad_asf(kAsf.substr(0, kAsf.find(":hierarchy")), "32", "missing :hierarchy section");
}

TEST(BadFiles, MissingFileIsNotFound) {
  EXPECT_THROW(read_bvh("/nonexistent/x.bvh"), NotFound);
  EXPECT_THROW(read_asf_amc("/nonexistent/x.asf", "/nonexistent/x.amc"), NotFound);
}

}  // namespace
}  // namespace motion
