#pragma once
// A torch module's parameters and buffers in a libtorch archive, under `prefix.` names: written
// by training (weights.pt, trainer.pt), read by training's resume and by the torch generator.
#include <string>

#include <torch/torch.h>

namespace motion {

// Parameters and buffers of `module` under `prefix.` names.
void add_module(torch::serialize::OutputArchive& archive, const torch::nn::Module& module,
                const std::string& prefix);
// Copies every parameter and buffer of `module` from `path` (names `prefix.`...), checking
// presence, shape and finiteness; a NotFound or ParseError names the file and the first mismatch.
void load_module(const std::string& path, torch::nn::Module& module, const std::string& prefix);

}  // namespace motion
