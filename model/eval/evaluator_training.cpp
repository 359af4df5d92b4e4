#include "model/eval/evaluator_training.h"

#include <random>
#include <string>

#include "model/data/error.h"
#include "model/eval/feature_network_impl.h"

namespace motion::eval {

ClassifierReport classify_report(const FeatureNetwork& net, const WindowSet& windows) {
  const int labels = static_cast<int>(net.config().labels.size());
  ClassifierReport r;
  r.confusion.assign(labels, std::vector<int>(labels, 0));
  r.windows_per_label.assign(labels, 0);
  const std::vector<int> predicted = net.predict(windows);
  int correct = 0;
  for (int i = 0; i < windows.count(); ++i) {
    const int truth = windows.label[i];
    if (truth < 0 || truth >= labels)
      throw InvalidArgument("classify_report: window " + std::to_string(i) + " has label " +
                            std::to_string(truth) + " outside the network's " + std::to_string(labels));
    ++r.confusion[truth][predicted[i]];
    ++r.windows_per_label[truth];
    correct += predicted[i] == truth;
  }
  r.accuracy = windows.count() ? double(correct) / windows.count() : 0;
  int present = 0;
  for (int l = 0; l < labels; ++l)
    if (r.windows_per_label[l] > 0) {
      r.balanced_accuracy += double(r.confusion[l][l]) / r.windows_per_label[l];
      ++present;
    }
  if (present) r.balanced_accuracy /= present;
  return r;
}

ClassifierReport train_evaluator(FeatureNetwork& net, const std::vector<LabelledClip>& train,
                                 const WindowSet& test, const EvaluatorTrainingConfig& config,
                                 const ProgressFn& progress) {
  const FeatureNetworkConfig& c = net.config();
  const int labels = static_cast<int>(c.labels.size());
  if (config.steps < 1 || config.batch < 1 || !(config.learning_rate > 0))
    throw InvalidArgument("train_evaluator: steps and batch must be >= 1 and the learning rate > 0");
  // Clips of each label, with the number of window starts each offers (its sampling weight).
  std::vector<std::vector<int>> by_label(labels);
  std::vector<std::vector<double>> weights(labels);
  for (size_t i = 0; i < train.size(); ++i) {
    const auto& lc = train[i];
    if (lc.label < 0 || lc.label >= labels)
      throw InvalidArgument("train_evaluator: clip " + lc.clip.trial + " has label index " +
                            std::to_string(lc.label) + " outside [0, " + std::to_string(labels) + ")");
    if (lc.clip.joints != c.joints || lc.clip.frames < 1)
      throw InvalidArgument("train_evaluator: clip " + lc.clip.trial + " has " +
                            std::to_string(lc.clip.joints) + " joints and " +
                            std::to_string(lc.clip.frames) + " frames, expected " +
                            std::to_string(c.joints) + " joints");
    by_label[lc.label].push_back(static_cast<int>(i));
    weights[lc.label].push_back(std::max(1, lc.clip.frames - c.window + 1));
  }
  std::vector<int> present;
  for (int l = 0; l < labels; ++l)
    if (!by_label[l].empty()) present.push_back(l);
  if (present.size() < 2) throw InvalidArgument("train_evaluator: training clips cover fewer than 2 labels");
  std::vector<std::discrete_distribution<int>> pick_clip;
  for (int l = 0; l < labels; ++l)
    pick_clip.emplace_back(weights[l].begin(), weights[l].end());

  std::mt19937_64 rng(config.seed);
  torch::manual_seed(config.seed);
  auto& module = net.impl().module;
  torch::optim::Adam optimizer(module->parameters(), torch::optim::AdamOptions(config.learning_rate));
  std::uniform_int_distribution<size_t> pick_label(0, present.size() - 1);
  double running_loss = 0;
  int running = 0;
  for (int step = 1; step <= config.steps; ++step) {
    WindowSet batch;
    batch.length = c.window;
    batch.joints = c.joints;
    for (int b = 0; b < config.batch; ++b) {
      const int label = present[pick_label(rng)];
      const auto& clip = train[by_label[label][pick_clip[label](rng)]].clip;
      const int starts = std::max(1, clip.frames - c.window + 1);
      append_window(clip, std::uniform_int_distribution<int>(0, starts - 1)(rng), c.frame, label, batch);
    }
    module->train();
    auto input = window_tensor(batch, 0, batch.count());
    auto target = torch::tensor(std::vector<int64_t>(batch.label.begin(), batch.label.end()));
    auto loss = torch::nn::functional::cross_entropy(module->logits(input), target);
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
    running_loss += loss.item<double>();
    ++running;
    if (progress && (step % 10 == 0 || step == config.steps)) {
      progress({{"event", "progress"}, {"step", step}, {"steps", config.steps}, {"loss", running_loss / running}});
      running_loss = 0;
      running = 0;
    }
    if (progress && test.count() > 0 && step % config.eval_every == 0 && step < config.steps) {
      const ClassifierReport r = classify_report(net, test);
      progress({{"event", "eval"}, {"step", step}, {"test_accuracy", r.accuracy},
                {"balanced_accuracy", r.balanced_accuracy}});
    }
  }
  module->eval();
  return test.count() > 0 ? classify_report(net, test) : ClassifierReport{};
}

}  // namespace motion::eval
