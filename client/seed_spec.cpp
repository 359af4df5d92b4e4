#include "client/seed_spec.h"

#include <stdexcept>

namespace motion::client {

v1::Seed parse_seed(const std::string& spec) {
  v1::Seed seed;
  if (spec.empty() || spec == "random") {
    seed.mutable_random();
    return seed;
  }
  const auto colon = spec.find(':');
  auto* d = seed.mutable_dataset();
  d->set_trial(spec.substr(0, colon));
  if (d->trial().empty()) throw std::invalid_argument("--seed '" + spec + "': empty trial name");
  if (colon != std::string::npos) {
    const std::string frame = spec.substr(colon + 1);
    size_t used = 0;
    long value = -1;
    try {
      value = std::stol(frame, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != frame.size() || frame.empty() || value < 0 || value > 1000000000)
      throw std::invalid_argument("--seed '" + spec + "': frame '" + frame +
                                  "' is not a non-negative integer");
    d->set_frame(static_cast<int32_t>(value));
  }
  return seed;
}

v1::OutputFormat parse_format(const std::string& name) {
  if (name == "channels") return v1::OUTPUT_FORMAT_CHANNELS;
  if (name == "positions") return v1::OUTPUT_FORMAT_POSITIONS;
  if (name == "features") return v1::OUTPUT_FORMAT_FEATURES;
  throw std::invalid_argument("--format '" + name + "': expected channels, positions or features");
}

v1::StyleMode parse_style(const std::string& name) {
  if (name.empty()) return v1::STYLE_MODE_UNSPECIFIED;
  if (name == "ones") return v1::STYLE_MODE_ONES;
  if (name == "current") return v1::STYLE_MODE_CURRENT;
  throw std::invalid_argument("--style '" + name + "': expected ones or current");
}

}  // namespace motion::client
