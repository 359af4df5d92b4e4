#pragma once
// Which engine runs a model in the tools: the native one the server runs (the default, so what is
// measured is what is served) or libtorch (training-time checks). Torch-free header.
#include <memory>
#include <string>

#include "model/generate/generator.h"

namespace motion {

enum class Engine { kNative, kTorch };

// "native" | "torch"; InvalidArgument naming `flag` and the allowed names otherwise.
Engine parse_engine(const std::string& name, const std::string& flag = "--engine");
const char* engine_name(Engine engine);

// load_native_generator or load_generator (`threads` is torch's; the native engine runs on the
// calling thread). The same errors as those.
std::unique_ptr<Generator> load_engine(Engine engine, const std::string& model_dir, int threads,
                                       bool joint_limits = true, bool filters = true);

}  // namespace motion
