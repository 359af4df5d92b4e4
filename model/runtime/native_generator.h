#pragma once
// The torch-free Generator: the same start/step/output semantics as the torch one (they share
// GeneratorBase), the forward pass in native_net.h over buffers preallocated at load.
#include <memory>
#include <string>

#include "model/generate/generator.h"

namespace motion {

inline constexpr int kDefaultNativeMaxBatch = 256;

// Loads dir/manifest.json and the native weights file it names (checking its CRC-32 and every
// tensor's shape). A step of more than `max_batch` sessions runs in chunks of max_batch. The
// forward pass runs on the calling thread (OpenBLAS may add its own; OMP_NUM_THREADS=1 keeps it
// on one). Throws NotFound (no directory, manifest, weights file or manifest entry) or
// ParseError naming what differs. `joint_limits` and `filters` as load_generator's.
std::unique_ptr<Generator> load_native_generator(const std::string& model_dir,
                                                 bool joint_limits = true,
                                                 int max_batch = kDefaultNativeMaxBatch,
                                                 bool filters = true);

}  // namespace motion
