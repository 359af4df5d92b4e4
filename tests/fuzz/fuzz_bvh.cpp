// libFuzzer: BVH text -> parse_bvh; what parses must also write, re-read, run FK and features.
#include <cstdint>
#include <string>

#include "model/data/bvh.h"
#include "model/data/error.h"
#include "model/data/features.h"
#include "model/data/kinematics.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  motion::Motion m;
  try {
    m = motion::parse_bvh(text, "fuzz.bvh");
  } catch (const motion::ParseError&) {
    return 0;  // rejected with a message: fine
  }
  const motion::Motion back = motion::parse_bvh(motion::write_bvh(m, 17), "rewritten.bvh");
  if (back.values != m.values || back.frames != m.frames) __builtin_trap();
  if (m.frames > 0) motion::joint_positions(m.skeleton, m.frame(0));
  try {
    const motion::FeatureLayout layout = motion::FeatureLayout::for_skeleton(m.skeleton);
    motion::to_features(layout, m);
  } catch (const motion::InvalidArgument&) {
    // A root without three distinct rotation axes has no feature layout.
  }
  return 0;
}
