#pragma once
// The generator: the one way anything runs the network. Torch-free on purpose, so the server
// and the tools compile without torch headers; the implementation lives in generator.cpp.
#include <array>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "model/data/control.h"
#include "model/generate/steering.h"
#include "model/data/data_licence.h"

namespace motion {

// Style input of the decoder's adaptive blocks at inference (paper section 3.6).
enum class StyleMode { kOnes, kCurrent };
// What a step returns for each session.
enum class OutputFormat {
  kChannels,   // BVH channel values of the model's skeleton, root integrated (file units, degrees)
  kPositions,  // joint world positions, metres, x y z per joint in skeleton order
  kFeatures,   // the model's normalised pose features
};

// Where a session starts.
struct Seed {
  enum class Kind { kRandom, kDataset, kPose };
  Kind kind = Kind::kRandom;
  std::string trial;          // kDataset: a trial of the checkpoint's seed set (e.g. "02_01")
  int frame = 0;              // kDataset: frame index at the model's fps
  std::vector<double> pose;   // kPose: one frame of BVH channel values (all channels)
  std::vector<double> previous_pose;  // kPose, optional: the frame before, for a velocity
};

// What a client needs to interpret the output: the skeleton and the layout of each format.
struct ModelInfo {
  std::string version;             // directory name under the models root
  std::string variant;             // adain | none | gru | lstm
  std::string bvh_hierarchy;       // BVH HIERARCHY section text of the skeleton
  std::vector<std::string> joint_names;
  std::vector<int> joint_parents;  // -1 for the root
  std::vector<std::string> channel_names;  // "Hips.Xposition", ... (kChannels layout)
  std::vector<std::string> feature_names;  // kFeatures layout
  double fps = 30;
  double unit_metres = 0;          // metres per file unit of the kChannels translation values
  StyleMode default_style = StyleMode::kCurrent;
  std::vector<std::string> seed_trials;    // trials usable as Seed::Kind::kDataset
  std::vector<int> seed_trial_frames;      // frames of each seed trial at the model's fps
  std::vector<std::string> seed_trial_labels;  // label of each seed trial (walk, run, ...)
  std::vector<DataSource> data_sources;    // what it was trained on, under which licences
  std::optional<ControlRange> control;     // model.control: SessionState::control steers it
};

// One foot's contact and lock (foot_lock.h), world coordinates in file units.
struct FootContact {
  bool started = false, contact = false, locked = false;
  std::array<double, 3> input{};                  // the animated toe, last frame
  std::array<double, 3> position{}, velocity{};   // the toe the output shows
  std::array<double, 3> point{};                  // where a locked toe stays
  std::array<double, 3> offset{}, offset_velocity{};  // the blend after a switch, decaying
};
struct FootState {
  std::array<FootContact, 2> feet;  // left, right
  bool started = false;
  double lowest = 0;  // how high the lowest toe has been of late (a minimum that creeps up)
  double drop = 0;    // how far the body is lowered, following `lowest`
};

// The database frame the projector follows (filters.projection_interval): its index (-1: none
// yet), output frames since that frame's time (below the database's stride), and since it was
// last searched.
struct ProjectorState {
  int64_t frame = -1;
  int offset = 0, age = 0;
};

// One session's state: everything needed to produce its next frame. Small and copyable, so a
// client reconnecting elsewhere can continue from its last pose.
struct SessionState {
  std::vector<float> current;    // normalised features of the current pose
  std::vector<float> previous;   // the pose before (models that read two poses)
  std::vector<float> recurrent;  // gru/lstm hidden state, empty for adain/none
  // model.control: where the session is steered (control.h). Unsteered, a session keeps the
  // heading it started with, at its seed label's median speed (a pose seed with a previous pose:
  // its own speed; a pose alone: the slowest label's).
  ControlTarget control;
  double heading = 0;            // integrated root heading, radians about the up axis
  double turn_mean = 0;          // running mean of the predicted heading change (motion_filters.h)
  ProjectorState projector;      // filters.projection_interval
  std::vector<float> shown;      // the pose the output shows (filters.output_smoothing), else empty
  FootState feet;                // filters.foot_lock_halflife
  double position[2] = {0, 0};   // integrated root planar position, file units
  std::mt19937_64 rng;           // this session's own noise source
  std::vector<float> latent_noise;  // train.noise_halflife > 0: the AR(1) draw, before noise_scale
  float noise_scale = 1;         // temperature on the latent sample
  StyleMode style = StyleMode::kCurrent;
  OutputFormat format = OutputFormat::kChannels;
  int64_t frame = 0;             // frames produced so far
};

// The largest latent temperature a session takes (start, and the server's set_noise_scale).
inline constexpr float kMaxNoiseScale = 10;

// A seed pose (and its previous pose) must have one value per channel of
// ModelInfo::channel_names, each finite and within kMaxPoseValue (BVH centimetres and degrees;
// far beyond any pose, and small enough that the features stay finite). Throws InvalidArgument
// naming `field`, the value's index and its channel. Generator::start checks its seed with it;
// the server checks a request's first, so its error names the request's field.
inline constexpr double kMaxPoseValue = 1e6;
void check_pose_values(const double* values, size_t count, const std::vector<std::string>& channel_names,
                       const std::string& field);

class Generator {
 public:
  virtual ~Generator() = default;
  virtual const ModelInfo& info() const = 0;

  // A new session at `seed`. Throws InvalidArgument (bad pose size, non-finite values, noise
  // scale outside [0, kMaxNoiseScale]) or NotFound (unknown trial, frame out of range).
  virtual SessionState start(const Seed& seed, uint64_t rng_seed, float noise_scale,
                             StyleMode style, OutputFormat format) const = 0;

  // Advances every state by one frame in one batched forward pass; out[i] receives the new
  // pose of states[i] in that state's format. The result for a state does not depend on which
  // other states share the batch (up to float rounding of the batched matrix products).
  virtual void step(const std::vector<SessionState*>& states,
                    std::vector<std::vector<float>>& out) const = 0;

  // The state's current pose in its format (the frame a session shows before its first step).
  virtual std::vector<float> output(const SessionState& state) const = 0;
};

// Loads a checkpoint directory (manifest.json + weights), validating it; `threads` is the
// intra-op thread count of this generator's forward passes. `joint_limits` clamps every channel to
// its training range widened by 10% after each step; `filters` runs the manifest's filters
// (motion_filters.h) before it (both off: the raw network). Throws NotFound / ParseError.
std::unique_ptr<Generator> load_generator(const std::string& model_dir, int threads,
                                          bool joint_limits = true, bool filters = true);

}  // namespace motion
