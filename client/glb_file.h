#pragma once
// A glTF 2.0 binary file of streamed frames (motionctl stream --format glb): the session's
// skeleton and channel values through model/data's glTF writer, the model's licence as the
// asset's copyright.
#include <string>
#include <vector>

#include "client/licence_text.h"
#include "motion/v1/motion.pb.h"

namespace motion::client {

// `values` holds frames * channels numbers of `skeleton`, frame after frame; `fps` is the
// model's. Throws std::invalid_argument for a ragged frame buffer, motion::ParseError or
// InvalidArgument for a skeleton it cannot write.
std::string glb_file(const v1::Skeleton& skeleton, const std::vector<float>& values, double fps,
                     const DataSources& sources);

}  // namespace motion::client
