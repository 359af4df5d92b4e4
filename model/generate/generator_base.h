#pragma once
// What every Generator implementation shares (torch-free): the model's info, session start from
// a seed, the batch inputs of a step (poses, style, noise in one order), and what follows the
// network: joint-limit clamp, heading/position integration and the output formats. The torch and
// native engines differ only in the forward pass between gather() and finish().
#include "model/generate/foot_lock.h"
#include "model/generate/generator.h"
#include "model/generate/motion_filters.h"
#include "model/generate/model_spec.h"

namespace motion {

class GeneratorBase : public Generator {
 public:
  GeneratorBase(ModelSpec spec, bool joint_limits, bool filters);

  const ModelInfo& info() const override { return info_; }
  SessionState start(const Seed& seed, uint64_t rng_seed, float noise_scale, StyleMode style,
                     OutputFormat format) const override;
  std::vector<float> output(const SessionState& state) const override;
  const ModelSpec& spec() const { return spec_; }

 protected:
  // Writes state b's row of each (B, D) / (B, step_latent) / (B, state_size) input, drawing its
  // noise and moving its session code.
  void gather(SessionState& s, int64_t b, float* cur, float* prev, float* style, float* eps,
              float* hidden) const;
  // Advances `s` to the network's next pose (and recurrent state) and writes its output to out.
  void finish(SessionState& s, const float* next, const float* hidden, std::vector<float>& out) const;
  void check_state(const SessionState& s) const;

 private:
  void clamp_to_limits(std::vector<float>& features) const;
  void write_control(const SessionState& s, float* out) const;  // ControlStats::size() values
  double root_speed(const SessionState& s) const;                // m/s of its current pose's step
  // The pose a state's output shows: its current pose, or the smoothed one (motion_filters.h).
  static const std::vector<float>& shown_pose(const SessionState& s) {
    return s.shown.empty() ? s.current : s.shown;
  }
  std::vector<double>& channel_values(const SessionState& s) const;
  // A pose's BVH channel values as the state's format says (channels or positions), into out.
  void write_channels(const SessionState& s, const std::vector<double>& channels, std::vector<float>& out) const;
  void pose_features(const Seed& seed, std::vector<float>& cur, std::vector<float>& prev,
                     SessionState& s) const;

  ModelSpec spec_;
  int state_size_;
  double noise_rho_;  // the latent noise's per-frame correlation (train.noise_halflife)
  bool joint_limits_;
  MotionFilters filters_;
  FootLock foot_lock_;
  ModelInfo info_;
};

}  // namespace motion
