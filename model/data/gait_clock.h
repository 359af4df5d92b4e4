#pragma once
// The gait clock (docs/MODEL.md, "Session 14"): a stride phase per frame, fed to the network as
// two input-only features (sin, cos) after the phase-conditioned controllers (PFNN, DeepPhase):
// the network is taught each real frame's phase, and the generator advances the clock at the
// seed's own rate, so a rollout cannot settle on still legs or legs in step while the clock runs.
#include <vector>

#include "model/data/features.h"
#include "model/data/skeleton.h"

namespace motion {

// The ankle joint of one side (0 left, 1 right), found by name: LeftFoot, lFoot, lfoot (and the
// right-hand names). Throws InvalidArgument naming the side and the names looked for.
int find_ankle(const Skeleton& skeleton, int side);

// Stride phase of every frame (radians, unwrapped, increasing): the left ankle's lead over the
// right along the body's facing (up x (right hip - left hip), the hips being the ankles'
// grandparents) crosses zero upwards at phase 0 (mod 2 pi) and downwards at pi, with hysteresis
// (a crossing counts once the lead passes 20% of its RMS on the other side); linear in time
// between crossings, and at the clip's mean rate before the first and after the last. Throws
// InvalidArgument when the feet pass each other fewer than twice (no stride to time).
std::vector<double> stride_phase(const Motion& motion);

// Writes sin and cos of stride_phase(motion) into the clip's clock features (layout.clock, +1).
// No-op for a layout without a clock.
void set_gait_clock(const FeatureLayout& layout, const Motion& motion, FeatureClip& clip);

}  // namespace motion
