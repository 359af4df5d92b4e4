// Motion-data benchmarks: read every file of ../shared/data, and build the 30 fps walk+run dataset.
#include <benchmark/benchmark.h>

#include "model/data/bvh.h"
#include "model/data/dataset.h"
#include "model/data/kinematics.h"
#include "model/data/text_scan.h"

namespace {

const std::string kCmu = MOTION_DATA_DIR "/cmu";

// Every index.tsv row (BVH and ASF/AMC), parsed from disk.
void BM_ReadAllFiles(benchmark::State& state) {
  const auto rows = motion::read_index(kCmu + "/index.tsv");
  for (auto _ : state) {
    long frames = 0;
    for (const auto& r : rows) frames += motion::read_trial(kCmu, r, false).frames;
    benchmark::DoNotOptimize(frames);
    state.counters["frames"] = static_cast<double>(frames);
  }
  state.counters["files"] = static_cast<double>(rows.size());
}
BENCHMARK(BM_ReadAllFiles)->Unit(benchmark::kMillisecond);

// Dataset::load with the defaults: mb walk+run, 30 fps, four phases per trial, features, normaliser.
void BM_LoadWalkRunDataset(benchmark::State& state) {
  motion::DatasetConfig config;
  config.data_root = kCmu;
  for (auto _ : state) {
    const motion::Dataset ds = motion::Dataset::load(config);
    benchmark::DoNotOptimize(ds.train.data());
    state.counters["pairs"] = static_cast<double>(ds.pairs(ds.train).count());
  }
}
BENCHMARK(BM_LoadWalkRunDataset)->Unit(benchmark::kMillisecond);

// The whole job of the target: read everything, then build the dataset.
void BM_ReadAllThenDataset(benchmark::State& state) {
  const auto rows = motion::read_index(kCmu + "/index.tsv");
  motion::DatasetConfig config;
  config.data_root = kCmu;
  for (auto _ : state) {
    for (const auto& r : rows) benchmark::DoNotOptimize(motion::read_trial(kCmu, r, false).frames);
    benchmark::DoNotOptimize(motion::Dataset::load(config).train.size());
  }
}
BENCHMARK(BM_ReadAllThenDataset)->Unit(benchmark::kMillisecond);

// Parsing alone (text already in memory), MB/s, on the largest mb file (01_06, 3.9 MB).
void BM_ParseBvh(benchmark::State& state) {
  const std::string path = kCmu + "/mb/01/01_06.bvh";
  const std::string text = motion::read_file(path);
  for (auto _ : state) benchmark::DoNotOptimize(motion::parse_bvh(text, path).frames);
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * text.size());
}
BENCHMARK(BM_ParseBvh)->Unit(benchmark::kMillisecond);

// Forward kinematics throughput, frames per second.
void BM_ForwardKinematics(benchmark::State& state) {
  const motion::Motion m = motion::read_bvh(kCmu + "/mb/07/07_05.bvh");
  for (auto _ : state) benchmark::DoNotOptimize(motion::joint_positions(m).data());
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * m.frames);
}
BENCHMARK(BM_ForwardKinematics)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
