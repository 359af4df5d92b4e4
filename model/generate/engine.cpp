#include "model/generate/engine.h"

#include "model/data/error.h"
#include "model/runtime/native_generator.h"

namespace motion {

Engine parse_engine(const std::string& name, const std::string& flag) {
  if (name == "native") return Engine::kNative;
  if (name == "torch") return Engine::kTorch;
  throw InvalidArgument(flag + " must be native or torch, got '" + name + "'");
}

const char* engine_name(Engine engine) { return engine == Engine::kNative ? "native" : "torch"; }

std::unique_ptr<Generator> load_engine(Engine engine, const std::string& model_dir, int threads,
                                       bool joint_limits, bool filters) {
  if (engine == Engine::kNative)
    return load_native_generator(model_dir, joint_limits, kDefaultNativeMaxBatch, filters);
  return load_generator(model_dir, threads, joint_limits, filters);
}

}  // namespace motion
