#pragma once
// Validation of request fields and conversion between motion.v1 messages and the generator's
// types. Every error is an InvalidArgument / NotFound whose message starts with the field path.
#include <string>
#include <vector>

#include "model/generate/generator.h"
#include "motion/v1/models.pb.h"
#include "motion/v1/motion.pb.h"

namespace motion::server {

// `field` is the path of the message in the request, e.g. "open.seed".
Seed to_seed(const v1::Seed& seed, const ModelInfo& info, const std::string& field);
StyleMode to_style(v1::StyleMode style, const ModelInfo& info, const std::string& field);
OutputFormat to_format(v1::OutputFormat format, const std::string& field);
// Unset = 1; finite and in [0, 10].
float to_noise_scale(bool has_value, float value, const std::string& field);

v1::StyleMode to_proto(StyleMode style);
v1::OutputFormat to_proto(OutputFormat format);
void fill_skeleton(const ModelInfo& info, v1::Skeleton* out);
// Names of a frame's values in `format`.
std::vector<std::string> value_names(const ModelInfo& info, OutputFormat format);
void fill_model_detail(const ModelInfo& info, v1::ModelDetail* out);

// The server-chosen noise seed for a request that left it 0.
uint64_t random_rng_seed();

}  // namespace motion::server
