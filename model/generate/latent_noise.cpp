#include "model/generate/latent_noise.h"

#include <cmath>

namespace motion {

double noise_correlation(double halflife, double fps) {
  return halflife > 0 ? std::exp2(-1.0 / (halflife * fps)) : 0;
}

void draw_latent_noise(std::mt19937_64& rng, double rho, float scale, std::vector<float>& state,
                       float* out, int64_t size) {
  std::normal_distribution<float> normal;
  if (rho <= 0) {
    for (int64_t i = 0; i < size; ++i) out[i] = scale * normal(rng);
    return;
  }
  if (state.size() != static_cast<size_t>(size)) {
    state.resize(size);
    for (float& n : state) n = normal(rng);
  }
  const auto r = static_cast<float>(rho), fresh = std::sqrt(1 - r * r);
  for (int64_t i = 0; i < size; ++i) {
    state[i] = r * state[i] + fresh * normal(rng);
    out[i] = scale * state[i];
  }
}

}  // namespace motion
