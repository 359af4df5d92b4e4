#pragma once
// The generator's types as motion.v1 messages (requests.h goes the other way).
#include <memory>
#include <string>
#include <vector>

#include "model/generate/generator.h"
#include "model/generate/output_space.h"
#include "motion/v1/models.pb.h"
#include "motion/v1/motion.pb.h"
#include "server/engine/registry.h"

namespace motion::server {

v1::StyleMode to_proto(StyleMode style);
v1::OutputFormat to_proto(OutputFormat format);
void fill_skeleton(const ModelInfo& info, v1::Skeleton* out);
// The skeleton a client's frames refer to: the model's, or `output`'s (other axes or unit, or
// the client's rig).
void fill_skeleton(const ModelInfo& info, const OutputTransform* output, v1::Skeleton* out);
// What a session's retargeting matched, on a header whose output has a rig (else left unset).
void fill_retargeting(const Retarget& retarget, v1::Retargeting* out);
template <class Header>
void fill_retargeting(const OutputTransform* output, Header* h) {
  if (const Retarget* r = output ? output->retarget() : nullptr) fill_retargeting(*r, h->mutable_retargeting());
}
// The output space in use, every field resolved; `unit_metres` is the frames' length unit
// (0 for features).
void fill_output_space(const OutputSpace& space, OutputFormat format, double unit_metres,
                       v1::OutputSpace* out);
void fill_root_motion(const RootMotion& motion, v1::RootMotion* out);
RootMotion from_proto(const v1::RootMotion& motion);
// A session's frame rewriting, or null when its frames go out as the generator makes them.
// Throws InvalidArgument for a skeleton the space cannot be written on.
std::unique_ptr<OutputTransform> make_output_transform(const LoadedModel& model, OutputFormat format,
                                                       const OutputSpace& space);
// Names of a frame's values in `format`, on `output`'s skeleton when there is one.
std::vector<std::string> value_names(const ModelInfo& info, const OutputTransform* output, OutputFormat format);
void fill_model_detail(const ModelInfo& info, v1::ModelDetail* out);
void fill_control_range(const ControlRange& range, v1::ControlRange* out);
// A session's target (heading in degrees, within [0, 360); its motion style by name).
void fill_control(const ControlTarget& target, const ControlRange& range, v1::Control* out);
void fill_data_source(const DataSource& source, v1::DataSource* out);
// A model's data sources and whether they all allow commercial use, on each message that
// carries them (ModelSummary, ModelDetail, SessionHeader, GenerateHeader).
template <class Message>
void fill_data_sources(const std::vector<DataSource>& sources, Message* out) {
  for (const DataSource& s : sources) fill_data_source(s, out->add_data_sources());
  out->set_commercial_use(commercial_use(sources));
}

}  // namespace motion::server
