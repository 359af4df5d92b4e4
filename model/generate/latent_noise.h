#pragma once
// The latent noise a session draws each frame (train.noise_halflife, docs/MODEL.md "Lever 10").
#include <cstdint>
#include <random>
#include <vector>

namespace motion {

// The per-frame correlation rho of an AR(1) process whose correlation halves over `halflife`
// seconds at `fps` frames per second (0 for halflife 0).
double noise_correlation(double halflife, double fps);

// Writes `size` draws times `scale` to `out`. rho 0: independent N(0, 1) draws. rho > 0: `state`
// (the unscaled process, resized to `size` and drawn from N(0, 1) when it is not that size, so a
// new session starts stationary) moves to rho * state + sqrt(1 - rho^2) * N(0, 1): each frame's
// draw is still N(0, 1), as training drew it, but consecutive ones share rho of it.
void draw_latent_noise(std::mt19937_64& rng, double rho, float scale, std::vector<float>& state,
                       float* out, int64_t size);

}  // namespace motion
