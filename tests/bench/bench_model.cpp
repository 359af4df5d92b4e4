// Training throughput at the default batch size, generator step latency through libtorch and the
// native engine, and the machine's SGEMM peak, all in one run (docs/PERFORMANCE.md).
#include <benchmark/benchmark.h>

#include <memory>
#include <random>

#include <cblas.h>

#include "model/generate/generator.h"
#include "model/generate/motion_filters.h"
#include "model/runtime/native_generator.h"
#include "model/runtime/native_layers.h"
#include "model/generate/model_spec.h"
#include "model/net/motion_vae.h"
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

const std::string kShippedModel = std::string(MOTION_SOURCE_DIR) + "/models/default";

// Multiply-accumulates of one frame of the shipped model's network as torch runs it (counted from
// its config, not the manifest: manifests written before the count was fixed count transposed
// convolutions twice, docs/PERFORMANCE.md "Multiply-adds per frame").
// The native engine does the same work but for the last convolution's positions the head drops.
double shipped_macs_per_frame() {
  static const double macs = [] {
    const motion::ModelSpec spec = motion::read_model_spec(kShippedModel);
    const motion::MotionVae vae(spec.train.model,
                                motion::PoseShape::make(spec.layout.joint_of, spec.normalizer.constant));
    return vae->macs_per_frame();
  }();
  return macs;
}

// Steps `batch` sessions of `g` per iteration; counters: frames/s and network FLOP/s (2 per MAC).
void run_steps(benchmark::State& state, const motion::Generator& g, int batch,
               motion::OutputFormat format) {
  std::vector<motion::SessionState> states;
  for (int i = 0; i < batch; ++i)
    states.push_back(g.start(motion::Seed{}, i, 1.0f, g.info().default_style, format));
  std::vector<motion::SessionState*> pointers;
  for (auto& s : states) pointers.push_back(&s);
  std::vector<std::vector<float>> out;
  for (auto _ : state) g.step(pointers, out);
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["FLOPS"] = benchmark::Counter(2 * shipped_macs_per_frame() * batch * state.iterations(),
                                               benchmark::Counter::kIsRate);
}

// One batched generator step of the shipped model through libtorch: args batch size, intra-op
// threads, output format (0 channels, 2 features).
void BM_GeneratorStep(benchmark::State& state) {
  const int batch = static_cast<int>(state.range(0)), threads = static_cast<int>(state.range(1));
  const auto g = motion::load_generator(kShippedModel, threads);
  run_steps(state, *g, batch, static_cast<motion::OutputFormat>(state.range(2)));
}
BENCHMARK(BM_GeneratorStep)
    ->ArgsProduct({{1, 16, 256}, {1, 2}, {0, 2}})
    ->ArgNames({"batch", "threads", "format"})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

// The same step through the native engine (one thread), with the model's filters (1) or the raw
// network (0): what the projector and the smoothing cost per frame.
void BM_NativeStep(benchmark::State& state) {
  const int batch = static_cast<int>(state.range(0));
  const auto g = motion::load_native_generator(kShippedModel, true, motion::kDefaultNativeMaxBatch,
                                               state.range(2) != 0);
  run_steps(state, *g, batch, static_cast<motion::OutputFormat>(state.range(1)));
}
BENCHMARK(BM_NativeStep)
    ->ArgsProduct({{1, 16, 256}, {0, 2}, {0, 1}})
    ->ArgNames({"batch", "format", "filters"})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

// The projector's nearest-neighbour search alone over the shipped model's pose database: queries
// are its own frame pairs (a frame, its successor) moved by noise of 0.1 (the normalised features'
// scale is 1), as a rollout's state is near but not on the training motion.
void BM_ProjectorSearch(benchmark::State& state) {
  const motion::ModelSpec spec = motion::read_model_spec(kShippedModel);
  const motion::PoseDatabase& db = spec.pose_database;
  const motion::MotionFilters f(spec.train.filters, db, spec.manifest.at("fps").get<double>());
  const size_t M = db.channels.size(), D = static_cast<size_t>(spec.layout.dim());
  std::mt19937 rng(1);
  std::normal_distribution<float> noise(0.0f, 0.1f);
  std::vector<std::vector<float>> poses(64, std::vector<float>(D, 0.0f)), previous = poses;
  for (size_t q = 0; q < poses.size(); ++q) {
    const size_t n = rng() % db.frames();
    for (size_t m = 0; m < M; ++m) {
      previous[q][db.channels[m]] = db.poses[n * M + m] + noise(rng);
      poses[q][db.channels[m]] = db.next[n * M + m] + noise(rng);
    }
  }
  size_t q = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.nearest(poses[q].data(), previous[q].data()));
    q = (q + 1) % poses.size();
  }
  state.counters["frames"] = static_cast<double>(db.frames());
}
BENCHMARK(BM_ProjectorSearch)->Unit(benchmark::kMicrosecond);

// The machine's SGEMM peak through the same BLAS the engines call: square n x n products. On this
// CPU (AMD Zen 5) OpenBLAS 0.3.21 runs its Haswell (AVX2) kernels, half the core's peak; with
// OPENBLAS_CORETYPE=SKYLAKEX set it runs AVX-512 ones, the BLAS peak of the roofline.
void BM_SgemmPeak(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<float> a(n * n, 0.5f), b(n * n, 0.25f), c(n * n);
  for (auto _ : state) {
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, n, n, n, 1.0f, a.data(), n, b.data(), n,
                0.0f, c.data(), n);
    benchmark::DoNotOptimize(c.data());
  }
  state.counters["FLOPS"] = benchmark::Counter(2.0 * n * n * n * state.iterations(),
                                               benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SgemmPeak)->Arg(256)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same square products through the engine's own kernel (model/runtime: dense()).
void BM_DensePeak(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  motion::Dense layer;
  layer.out = layer.in = n;
  layer.weight.assign(static_cast<size_t>(n) * n, 0.5f);
  layer.bias.assign(n, 0.0f);
  motion::prepare_dense(layer);
  std::vector<float> x(static_cast<size_t>(n) * n, 0.25f), y(x.size());
  for (auto _ : state) {
    motion::dense(layer, x.data(), n, y.data());
    benchmark::DoNotOptimize(y.data());
  }
  state.counters["FLOPS"] = benchmark::Counter(2.0 * n * n * n * state.iterations(),
                                               benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DensePeak)->Arg(256)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
