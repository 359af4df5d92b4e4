#pragma once
// Command-line seed specs: "random", "TRIAL" or "TRIAL:FRAME" (a dataset seed, e.g. 02_01:40).
#include <string>

#include "motion/v1/motion.pb.h"

namespace motion::client {

// Throws std::invalid_argument naming the spec.
v1::Seed parse_seed(const std::string& spec);
// "channels" | "positions" | "features"; throws std::invalid_argument.
v1::OutputFormat parse_format(const std::string& name);
// "" (model default) | "ones" | "current"; throws std::invalid_argument.
v1::StyleMode parse_style(const std::string& name);

}  // namespace motion::client
