#pragma once
// What the generator does to each pose after the network and before the joint-limit clamp
// (docs/MODEL.md, "Filters after the network"). Part of the model's output: the manifest's
// config says which run (`[filters]` of the training config), and each is switchable off to show
// the raw network.
// Torch-free: both engines share it through GeneratorBase.
#include <cstddef>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/generate/generator.h"
#include "model/generate/pose_search.h"
#include "model/runtime/native_weights.h"

namespace motion {

struct Normalizer;

struct FilterConfig {
  // Share of each step's change of pose kept from the step before (0: off): a one-pole low-pass
  // of the pose velocity. It keeps the speed (its fixed point is the network's own step) and
  // takes out the frame-to-frame jitter of a latent drawn anew every frame.
  double smoothing = 0;
  // The same low-pass on what the output shows only (0: off): the state the network reads keeps
  // its own motion, so the gait keeps its frequency; the shown pose trails it by a frame or two.
  double output_smoothing = 0;
  // Pull toward real motion per frame (0: off; after Learned Motion Matching's projector, by
  // nearest neighbour): the training frame nearest to the state (x_t, x_t - x_t-1) is found, and
  // next += projection x (that frame's successor - next) on the searched body channels. Pulling
  // toward the successor, not the match itself, keeps the motion going (pulled toward the match,
  // a rollout settles on one pose: measured, docs/MODEL.md). The search key is (pose,
  // velocity_weight x pose change) in a PCA space of `projection_rank` dimensions over training
  // frames taken every `projection_stride` frames.
  double projection = 0;
  double velocity_weight = 1;
  int projection_rank = 32;
  int projection_stride = 2;
  // Frames from one search of the projector to the next (0 or 1: every frame). Between them
  // it follows its match: it pulls toward the real frames after the match in turn, as motion
  // matching plays its clip on (the frames between two stored ones interpolated), so a state
  // cannot settle where the network's step and the pull cancel: the target keeps moving. Only
  // frames with that many frames of their clip after them are searched (a clip's end would
  // otherwise be a match to settle on).
  int projection_interval = 0;
  // Time constant of the heading-drift correction (0: off): the heading change the network
  // predicts, minus its own running mean over this many seconds, so a constant turn fades while
  // turns of a few seconds stay.
  double heading_seconds = 0;
  // Foot locking with two-bone IK on the shown pose (foot_lock.h; 0: off): the halflife (s) of
  // the blend after a foot locks or lets go. A toe lower than contact_height (m above its
  // ground) and slower than contact_speed (m/s, horizontal) starts a contact.
  double foot_lock_halflife = 0;
  double contact_height = 0.05;
  double contact_speed = 0.5;

  bool enabled() const {
    return smoothing > 0 || output_smoothing > 0 || projection > 0 ||
           heading_seconds > 0 || foot_lock_halflife > 0;
  }
  void validate() const;  // InvalidArgument naming the field
};

void to_json(nlohmann::json& j, const FilterConfig& c);
void from_json(const nlohmann::json& j, FilterConfig& c);  // missing keys keep their defaults

inline constexpr char kPoseDatabaseFile[] = "projection.native";

// The projector's training poses (normalised features), written in the native weights format
// (docs/NATIVE_WEIGHTS.md) as tensors "channels" (M), "mean" (2M), "basis" (K x 2M), "keys"
// (N x K), "poses" (N x M), "next" (N x M, each frame's successor) and "clip" (N, each frame's
// clip; consecutive frames of a clip are projection_stride frames apart). "clip" is optional
// (databases written before it have none) and needed only by projection_interval.
struct PoseDatabase {
  std::vector<int> channels;   // feature index of each searched and pulled channel
  std::vector<float> mean;     // of the key (pose, velocity_weight x change), 2M
  std::vector<float> basis;    // K principal directions of the key, row-major K x 2M
  std::vector<float> keys;     // every frame's key in that basis, N x K
  std::vector<float> poses;    // every frame's searched channels, N x M
  std::vector<float> next;     // the same channels of the frame after it, N x M
  std::vector<int> clip;       // N clip numbers, or empty
  size_t rank() const { return channels.empty() ? 0 : basis.size() / (2 * channels.size()); }
  size_t frames() const { return rank() ? keys.size() / rank() : 0; }
};

std::vector<NativeTensor> encode_pose_database(const PoseDatabase& db);
// Checks every size against the others; `where` starts each ParseError.
PoseDatabase decode_pose_database(const std::vector<NativeTensor>& tensors, int feature_dim,
                                  const std::string& where);

class MotionFilters {
 public:
  MotionFilters() = default;
  // `db` may be empty when config.projection is 0. Throws InvalidArgument when it is not.
  MotionFilters(FilterConfig config, PoseDatabase db, double fps);

  bool active() const { return config_.enabled(); }
  // Moves `shown` (D values; empty: starts at `pose`) toward the state's new pose.
  void show(const std::vector<float>& pose, std::vector<float>& shown) const;
  // Filters the network's next pose `next` (normalised, D values) of a state whose last two poses
  // are `before` and `cur`; `turn_mean` (the state's running mean heading change, radians per
  // frame) and `followed` are the state's, updated. Allocation-free.
  void apply(const float* before, const float* cur, float* next, double& turn_mean,
             ProjectorState& followed, const Normalizer& normalizer) const;
  // Index of the searched database frame nearest to the key of (pose, pose - previous).
  size_t nearest(const float* pose, const float* previous) const;

 private:
  // Pulls `next` toward the real frame after the state's (searched, or followed on).
  void project(const float* before, const float* cur, float* next, ProjectorState& followed) const;

  FilterConfig config_;
  PoseDatabase db_;
  PoseSearch search_;  // over the keys of the searched frames
  std::vector<uint32_t> searched_;  // their database frames; empty: all, in order
  double turn_rate_ = 0;  // weight of the newest heading change in the running mean
};

}  // namespace motion
