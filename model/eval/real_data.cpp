#include "model/eval/real_data.h"

#include <algorithm>

#include "model/data/error.h"
#include "model/data/features.h"
#include "model/data/kinematics.h"

namespace motion::eval {
namespace {

int find_any(const Skeleton& sk, std::initializer_list<const char*> names) {
  for (const char* n : names)
    if (int j = sk.find(n); j >= 0) return j;
  return -1;
}

}  // namespace

std::vector<PositionClip> position_clips(const FeatureLayout& layout, const std::vector<FeatureClip>& clips,
                                         double fps, std::vector<Motion>* motions) {
  std::vector<PositionClip> out;
  out.reserve(clips.size());
  const int joints = static_cast<int>(layout.skeleton.joints.size());
  for (const FeatureClip& c : clips) {
    Motion m = from_features(layout, c, 1.0 / fps);
    const std::vector<double> p = joint_positions(m);
    PositionClip pc{c.trial, c.label, m.frames, joints, std::vector<float>(p.begin(), p.end())};
    out.push_back(std::move(pc));
    if (motions) motions->push_back(std::move(m));
  }
  return out;
}

WindowFrame window_frame_for(const Skeleton& sk) {
  WindowFrame f;
  f.root = 0;
  f.left_hip = find_any(sk, {"LeftUpLeg", "lThigh", "lfemur", "UpperLeg_L", "LHipJoint"});
  f.right_hip = find_any(sk, {"RightUpLeg", "rThigh", "rfemur", "UpperLeg_R", "RHipJoint"});
  if (f.left_hip < 0 || f.right_hip < 0)
    throw InvalidArgument("evaluation: the skeleton has no hip joints (looked for LeftUpLeg/RightUpLeg, "
                          "lThigh/rThigh, lfemur/rfemur, UpperLeg_L/UpperLeg_R)");
  return f;
}

FootJoints foot_joints_for(const Skeleton& sk) {
  FootJoints f;
  for (auto names :
       {std::initializer_list<const char*>{"LeftToeBase", "lToe", "ltoes", "Toes_L", "LeftFoot", "lFoot", "lfoot", "Foot_L"},
        std::initializer_list<const char*>{"RightToeBase", "rToe", "rtoes", "Toes_R", "RightFoot", "rFoot", "rfoot", "Foot_R"}})
    if (int j = find_any(sk, names); j >= 0) f.feet.push_back(j);
  if (f.feet.empty())
    throw InvalidArgument("evaluation: the skeleton has no foot joints (looked for LeftToeBase/RightToeBase, "
                          "LeftFoot/RightFoot and their daz/ASF/bandai names)");
  return f;
}

LabelledData load_labelled_data(const std::string& data_root, const std::string& release,
                                const std::vector<std::string>& labels, double fps, const DatasetConfig& split) {
  if (labels.size() < 2) throw InvalidArgument("evaluator data: needs at least 2 labels");
  // Two groups, each split by its own Dataset: the model's labels (`split.labels`, as the model
  // splits them) and the rest. The model's group is always loaded with all of the model's labels:
  // the split's seeded shuffle runs over the selected labels in order, so only the same
  // selection reproduces the model's split.
  const std::vector<std::string>& model_labels = split.labels;
  const auto of_model = [&](const std::string& l) {
    return std::find(model_labels.begin(), model_labels.end(), l) != model_labels.end();
  };
  std::vector<std::string> locomotion, other;
  for (const std::string& l : labels)
    if (!of_model(l)) other.push_back(l);
  if (other.size() < labels.size()) locomotion = model_labels;
  const auto wanted = [&](const std::string& l) { return std::find(labels.begin(), labels.end(), l) != labels.end(); };
  LabelledData out;
  out.labels = labels;
  for (const auto* group : {&locomotion, &other}) {
    if (group->empty()) continue;
    DatasetConfig config;
    config.data_root = data_root;
    config.release = release;
    config.labels = *group;
    config.fps = fps;
    config.split_seed = split.split_seed;
    config.test_fraction = split.test_fraction;
    config.validation_fraction = split.validation_fraction;
    config.test_subjects = split.test_subjects;
    config.validation_subjects = split.validation_subjects;
    config.exclude_subjects = split.exclude_subjects;
    const Dataset ds = Dataset::load(config);
    if (out.layout.names.empty()) out.layout = ds.layout;
    else if (ds.layout.names != out.layout.names)
      throw ParseError("evaluator data: the labels' trials use different skeletons");
    for (const auto* part : {&ds.train, &ds.validation, &ds.test}) {
      auto clips = position_clips(ds.layout, *part, fps);
      auto& dst = part == &ds.train ? out.train : out.test;
      for (auto& c : clips)
        if (wanted(c.label)) dst.push_back(std::move(c));
    }
    for (const IndexRow& row : ds.rows) {
      if (!wanted(row.label)) continue;
      if (std::binary_search(ds.train_trials.begin(), ds.train_trials.end(), row.trial))
        out.train_trials.push_back(row.trial);
      else if (std::binary_search(ds.validation_trials.begin(), ds.validation_trials.end(), row.trial) ||
               std::binary_search(ds.test_trials.begin(), ds.test_trials.end(), row.trial))
        out.test_trials.push_back(row.trial);
    }
  }
  for (const std::string& l : labels) {
    const bool found = std::any_of(out.train.begin(), out.train.end(), [&](const PositionClip& c) { return c.label == l; });
    if (!found) throw NotFound("evaluator data: no training trial with label '" + l + "' in release " + release);
  }
  std::sort(out.train_trials.begin(), out.train_trials.end());
  std::sort(out.test_trials.begin(), out.test_trials.end());
  return out;
}

}  // namespace motion::eval
