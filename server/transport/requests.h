#pragma once
// The checks of every request field of MotionSynthesis, in one place, and the conversion to
// the generator's types: the server's limits (fps, frame and batch counts), the enums, the
// seed against the model, the noise scale. Every error is an InvalidArgument / NotFound /
// ResourceExhausted whose message starts with the field path ("open.fps: ...").
//
// The generator (GeneratorBase::start) checks the seed and the noise scale again, but its
// messages name no request field and it reports a dataset frame out of range as NotFound where
// the API promises INVALID_ARGUMENT; set_noise_scale never reaches it. So the server keeps
// these checks until the generator says which field is wrong (docs/SERVICE.md).
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "model/data/error.h"
#include "model/generate/generator.h"
#include "model/generate/output_space.h"
#include "motion/v1/motion.pb.h"
#include "server/engine/errors.h"
#include "server/engine/registry.h"
#include "server/operations/config.h"

namespace motion::server {

// An OpenSession's fields that need no model.
struct OpenParams {
  double fps = 0;
  int64_t max_frames = 0;  // the request's, else the server's max_frames_per_session (0 = none)
  float noise_scale = 1;
  OutputFormat format = OutputFormat::kChannels;
  OutputSpace output;
};
OpenParams check_open(const v1::OpenSession& open, const ServerConfig& config);

// A GenerateRequest's fields that need no model.
struct GenerateParams {
  int count = 0;
  int frames = 0;
  float noise_scale = 1;
  OutputFormat format = OutputFormat::kChannels;
  bool bvh = false;
  bool glb = false;
  OutputSpace output;
};
GenerateParams check_generate(const v1::GenerateRequest& request, const ServerConfig& config);

// `field` is the path of the message in the request, e.g. "open.seed".
Seed to_seed(const v1::Seed& seed, const ModelInfo& info, const std::string& field);
StyleMode to_style(v1::StyleMode style, const ModelInfo& info, const std::string& field);
OutputFormat to_format(v1::OutputFormat format, const std::string& field);
// The request's output space for `format`; unset fields take the defaults (OutputSpace).
OutputSpace to_output_space(const v1::OutputSpace& output, OutputFormat format, const std::string& field);
// What the generator makes for a client's `format`: channels whenever the output is rewritten
// (OutputTransform reads the root's rotation, which positions lack).
OutputFormat generator_format(OutputFormat format, const OutputSpace& output);
// Where a client's points are (Waypoint): the output space and format of its frames, and the
// leg scale of its rig (Retarget::leg_scale: the rig's root path is the model's scaled by it).
struct PointSpace {
  OutputSpace output;
  OutputFormat format = OutputFormat::kChannels;
  double leg_scale = 1;
};
// The PointSpace of frames that `transform` (nullptr: none) rewrites into `output`.
PointSpace point_space(const OutputSpace& output, OutputFormat format, const OutputTransform* transform);
// A Control message checked against the model (steering.h); heading in radians, waypoints moved
// from `points` onto the model's ground. An empty message is an empty request; any field for a
// model that takes no control is refused.
ControlRequest to_control(const v1::Control& control, const ModelInfo& info, const PointSpace& points,
                          const std::string& field);
// Timed controls (a joystick script): frames in [0, frames) (frames 0: any frame) in
// non-decreasing order; `field` is their path ("controls", "open.controls").
std::vector<std::pair<int64_t, ControlRequest>> to_timed_controls(
    const google::protobuf::RepeatedPtrField<v1::TimedControl>& controls, int64_t frames, const ModelInfo& info,
    const PointSpace& points, const std::string& field);
// Unset = 1; finite and in [0, 10].
float to_noise_scale(bool has_value, float value, const std::string& field);

// The server-chosen noise seed for a request that left rng_seed 0.
uint64_t random_rng_seed();

// The registry's version ("" = active), its errors prefixed with `field`.
std::shared_ptr<LoadedModel> resolve_model(ModelRegistry& registry, const std::string& version,
                                           const std::string& field);

// f(), with `field: ` in front of the message of a library or registry error it throws (the
// generator's and the registry's messages name no request field).
template <typename F>
auto with_field(const std::string& field, F&& f) {
  try {
    return f();
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(field + ": " + e.what());
  } catch (const NotFound& e) {
    throw NotFound(field + ": " + e.what());
  } catch (const FailedPrecondition& e) {
    throw FailedPrecondition(field + ": " + e.what());
  }
}

}  // namespace motion::server
