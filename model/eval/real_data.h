#pragma once
// Real motion for the evaluation: dataset clips as joint positions (metres) and as BVH channel
// frames (the seed poses of generated sequences), and the labelled data of the feature network.
#include <cstdint>
#include <string>
#include <vector>

#include "model/data/dataset.h"
#include "model/data/skeleton.h"
#include "model/eval/kinematic_checks.h"
#include "model/eval/pose_windows.h"

namespace motion::eval {

// Feature clips -> world joint positions, through from_features (heading and position integrated
// from 0) and forward kinematics, the same path the generator's position output takes. When
// `motions` is given it receives each clip's BVH channel frames.
std::vector<PositionClip> position_clips(const FeatureLayout& layout, const std::vector<FeatureClip>& clips,
                                         double fps, std::vector<Motion>* motions = nullptr);

// Root, hips and up axis of a skeleton, found by name (mb: LeftUpLeg/RightUpLeg, daz:
// lThigh/rThigh, ASF: lfemur/rfemur). Throws InvalidArgument naming the joints it looked for.
WindowFrame window_frame_for(const Skeleton& skeleton);
// Toe (or foot) joints of a skeleton by name; InvalidArgument when none is found.
FootJoints foot_joints_for(const Skeleton& skeleton);

// The feature network's data: clips of the given labels from `release`, split by trial with the
// split knobs of `split` (a model's [data] table: fractions, held-out and excluded subjects, seed,
// and its labels; its release and fps are not read). The model's labels are split exactly as the
// model's Dataset splits them (default walk and run), so the evaluator trains on none of a
// model's validation or test trials; the other labels are split among themselves the same way.
// `test` holds every held-out clip (validation and test).
struct LabelledData {
  FeatureLayout layout;
  std::vector<std::string> labels;
  std::vector<PositionClip> train, test;  // PositionClip::label holds the label name
  std::vector<std::string> train_trials, test_trials;
};
LabelledData load_labelled_data(const std::string& data_root, const std::string& release,
                                const std::vector<std::string>& labels, double fps, const DatasetConfig& split);

}  // namespace motion::eval
