#include "model/eval/evaluator_builder.h"

#include <algorithm>
#include <chrono>

#include "model/data/error.h"
#include "model/eval/real_data.h"

namespace motion::eval {

WindowSet labelled_windows(const std::vector<PositionClip>& clips, const std::vector<std::string>& labels,
                           int length, int stride, const WindowFrame& frame) {
  WindowSet w;
  w.length = length;
  for (const PositionClip& c : clips) {
    const auto it = std::find(labels.begin(), labels.end(), c.label);
    if (it == labels.end()) continue;
    for (int s : window_starts(c.frames, length, stride))
      append_window(c, s, frame, static_cast<int>(it - labels.begin()), w);
  }
  return w;
}

nlohmann::json build_evaluator(const EvaluatorBuildConfig& config, const ProgressFn& progress) {
  if (config.window < 2 || config.test_stride < 1 || !(config.fps > 0))
    throw InvalidArgument("train-evaluator: window must be >= 2, test stride >= 1 and fps > 0");
  const auto start = std::chrono::steady_clock::now();
  const LabelledData data = load_labelled_data(config.data_root, config.release, config.labels, config.fps, config.split);
  const Skeleton& sk = data.layout.skeleton;
  FeatureNetworkConfig nc;
  nc.joints = static_cast<int>(sk.joints.size());
  nc.window = config.window;
  nc.fps = config.fps;
  nc.labels = config.labels;
  for (const Joint& j : sk.joints) nc.joint_names.push_back(j.name);
  nc.frame = window_frame_for(sk);

  std::vector<LabelledClip> train;
  for (const PositionClip& c : data.train) {
    const int label = static_cast<int>(std::find(nc.labels.begin(), nc.labels.end(), c.label) - nc.labels.begin());
    train.push_back({c, label});
  }
  const WindowSet test = labelled_windows(data.test, nc.labels, nc.window, config.test_stride, nc.frame);
  if (progress)
    progress({{"event", "data"}, {"train_clips", train.size()}, {"test_windows", test.count()},
              {"train_trials", data.train_trials.size()}, {"test_trials", data.test_trials.size()}});

  FeatureNetwork net(nc, config.training.seed);
  const ClassifierReport report = train_evaluator(net, train, test, config.training, progress);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  nlohmann::json confusion = nlohmann::json::object();
  for (size_t t = 0; t < nc.labels.size(); ++t) {
    nlohmann::json row = nlohmann::json::object();
    for (size_t p = 0; p < nc.labels.size(); ++p) row[nc.labels[p]] = report.confusion[t][p];
    confusion[nc.labels[t]] = row;
  }
  nlohmann::json windows = nlohmann::json::object();
  for (size_t l = 0; l < nc.labels.size(); ++l) windows[nc.labels[l]] = report.windows_per_label[l];
  const nlohmann::json extra = {
      {"version", config.version},
      {"data", {{"release", config.release}, {"labels", config.labels}, {"fps", config.fps},
                {"split_seed", config.split.split_seed}, {"test_fraction", config.split.test_fraction},
                {"validation_fraction", config.split.validation_fraction},
                {"test_subjects", config.split.test_subjects},
                {"validation_subjects", config.split.validation_subjects},
                {"exclude_subjects", config.split.exclude_subjects},
                {"split", "walk/run split as a walk/run Dataset with these knobs; other labels split among themselves; "
                          "test_trials are every held-out trial (validation and test)"},
                {"train_trials", data.train_trials}, {"test_trials", data.test_trials}}},
      {"training", {{"steps", config.training.steps}, {"batch", config.training.batch},
                    {"learning_rate", config.training.learning_rate}, {"seed", config.training.seed},
                    {"sampling", "label-balanced, random window starts"}, {"seconds", seconds}}},
      {"test", {{"accuracy", report.accuracy}, {"balanced_accuracy", report.balanced_accuracy},
                {"stride", config.test_stride}, {"windows_per_label", windows}, {"confusion", confusion}}}};
  net.save(config.out_dir, extra);
  return FeatureNetwork::load(config.out_dir).manifest();
}

}  // namespace motion::eval
