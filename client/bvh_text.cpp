#include "client/bvh_text.h"

#include <fmt/format.h>

#include <stdexcept>

namespace motion::client {

std::string bvh_text(const std::string& hierarchy, int channels, const std::vector<float>& values,
                     double fps) {
  if (channels <= 0 || values.size() % static_cast<size_t>(channels) != 0)
    throw std::invalid_argument("bvh: " + std::to_string(values.size()) +
                                " values are not whole frames of " + std::to_string(channels));
  if (!(fps > 0)) throw std::invalid_argument("bvh: fps must be > 0");
  const size_t frames = values.size() / static_cast<size_t>(channels);
  fmt::memory_buffer out;
  out.append(hierarchy);
  if (!hierarchy.empty() && hierarchy.back() != '\n') out.push_back('\n');
  fmt::format_to(std::back_inserter(out), "MOTION\nFrames: {}\nFrame Time: {:.7f}\n", frames,
                 1.0 / fps);
  for (size_t f = 0; f < frames; ++f) {
    for (int c = 0; c < channels; ++c)
      fmt::format_to(std::back_inserter(out), c ? " {:.6g}" : "{:.6g}",
                     values[f * static_cast<size_t>(channels) + c]);
    out.push_back('\n');
  }
  return fmt::to_string(out);
}

}  // namespace motion::client
