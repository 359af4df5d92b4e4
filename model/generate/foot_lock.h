#pragma once
// Contact-aware foot locking with two-bone IK, the last thing the generator does to a pose it
// shows (docs/MODEL.md, "Foot locking"), after Learned Motion Matching's demo controller and game
// engines' foot placement. Heights are a foot's sole: the least of its points' heights above
// their planted heights (evaluation v2's definition). First the body is lowered by how high its
// lowest sole has stayed of late (a body that floats over a whole step: the pelvis offset of
// engines' foot placement). Then a foot whose sole is low and whose toe is slow is in contact; on
// contact its toe is locked where it is, set down so the sole touches the ground; the leg is bent
// by two-bone IK (hip, knee) so the toe stays there, the foot keeping its animated orientation;
// the lock lets go when the contact ends or the body has moved too far from it; every switch is
// blended by an inertializer (a critically damped offset), so no switch jumps. Output only: the
// network's state keeps its own pose. Torch-free.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/data/features.h"
#include "model/data/rotation.h"
#include "model/generate/generator.h"
#include "model/generate/leg_ik.h"

namespace motion {

struct FilterConfig;

// Each foot's points as evaluation v2 names them: the ankle, the toe joints below it and their
// End Sites ("LeftToeBase.end").
struct FootPoint {
  int joint = -1;
  bool end = false;  // the joint's End Site
};
// Where each foot point is when its foot is planted: the 5th percentile of its height over the
// training motion (what evaluation v2 calls a point's ground), file units, left then right. A
// foot's sole height is the least of its points' heights above their grounds.
struct FootGround {
  std::array<std::vector<std::string>, 2> points;
  std::array<std::vector<double>, 2> height;
};
void to_json(nlohmann::json& j, const FootGround& g);
void from_json(const nlohmann::json& j, FootGround& g);

// Each foot's points, the ankle first (found by name: LeftFoot, lFoot, lfoot); evaluation v2
// measures feet at the same points. Throws InvalidArgument naming the names it looked for.
std::array<std::vector<FootPoint>, 2> foot_points(const Skeleton& skeleton);
std::string point_name(const Skeleton& skeleton, const FootPoint& point);
// From the training trials as captured (each on its subject's own skeleton and the capture's
// floor, as evaluation v2 finds the ground): on a model skeleton whose legs differ from a
// subject's, feet planted at the model's own 5th percentile would stand centimetres off the
// floor (measured, docs/MODEL.md). nullopt for a model skeleton without ankles; throws
// InvalidArgument when a trial lacks one of the model's foot points or there are no frames.
std::optional<FootGround> estimate_foot_ground(const Skeleton& model, const std::vector<Motion>& trials, int up_axis);

class FootLock {
 public:
  FootLock() = default;
  // Throws InvalidArgument when a leg's hip, knee or ankle lacks three rotation channels or the
  // ground names other joints than the skeleton's toes.
  FootLock(const Skeleton& skeleton, int up_axis, const FootGround& ground, const FilterConfig& config,
           double fps);

  bool active() const { return halflife_ > 0; }
  // Locks the feet of one frame of BVH channel values (the skeleton's order) in place and
  // advances the session's contact state. Allocation-free after the first call on a thread.
  void apply(std::vector<double>& channels, FootState& feet) const;

 private:
  struct Leg : LegChain {
    FootPoint toe;  // the point a lock holds: the first toe joint, else the ankle's End Site
    std::vector<FootPoint> points;
    std::vector<double> ground;                  // each point's planted height, file units
  };
  double sole(const Leg& leg, const std::vector<Mat3>& rot, const std::vector<Vec3>& pos) const;
  void ground(FootState& state, std::vector<double>& channels, const std::vector<Mat3>& rot,
              std::vector<Vec3>& pos) const;
  void update_contact(const Vec3& toe, double sole, FootContact& foot) const;

  Skeleton skeleton_;
  std::array<Leg, 2> legs_;
  std::vector<char> chain_;  // per joint: on a path from the root to a foot point (FK runs those)
  int up_ = 1;
  int root_height_channel_ = -1;  // the root's position channel along the up axis
  double halflife_ = 0, dt_ = 1.0 / 30;
  double contact_height_ = 0, contact_speed_ = 0, unlock_radius_ = 0;  // file units (per second)
};

}  // namespace motion
