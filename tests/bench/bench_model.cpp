// Training throughput at the default batch size and generator step latency (docs/PERFORMANCE.md).
#include <benchmark/benchmark.h>

#include <memory>

#include "model/generate/generator.h"
#include "model/train/trainer.h"

namespace {

// Pairs (x_t, x_t+1) per second of the default training config on mb walk + run, one thread.
void BM_TrainPairs(benchmark::State& state) {
  motion::TrainConfig c;
  c.data.data_root = std::string(MOTION_DATA_DIR) + "/cmu";
  c.threads = static_cast<int>(state.range(0));
  static const motion::Dataset data = motion::Dataset::load(c.data);
  motion::Trainer trainer(c, data);
  for (auto _ : state) benchmark::DoNotOptimize(trainer.train_step());
  state.SetItemsProcessed(state.iterations() * c.batch * c.rollout);
  state.counters["batch"] = c.batch;
  state.counters["rollout"] = c.rollout;
}
BENCHMARK(BM_TrainPairs)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// One batched generator step of the shipped model: args batch size, intra-op threads.
void BM_GeneratorStep(benchmark::State& state) {
  const int batch = static_cast<int>(state.range(0)), threads = static_cast<int>(state.range(1));
  const auto g = motion::load_generator(std::string(MOTION_SOURCE_DIR) + "/models/default", threads);
  std::vector<motion::SessionState> states;
  for (int i = 0; i < batch; ++i)
    states.push_back(g->start(motion::Seed{}, i, 1.0f, g->info().default_style,
                              motion::OutputFormat::kChannels));
  std::vector<motion::SessionState*> pointers;
  for (auto& s : states) pointers.push_back(&s);
  std::vector<std::vector<float>> out;
  for (auto _ : state) g->step(pointers, out);
  state.SetItemsProcessed(state.iterations() * batch);
}
BENCHMARK(BM_GeneratorStep)
    ->ArgsProduct({{1, 16, 256}, {1, 2}})
    ->ArgNames({"batch", "threads"})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
