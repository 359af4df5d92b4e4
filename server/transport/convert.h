#pragma once
// The generator's types as motion.v1 messages (requests.h goes the other way).
#include <string>
#include <vector>

#include "model/generate/generator.h"
#include "motion/v1/models.pb.h"
#include "motion/v1/motion.pb.h"

namespace motion::server {

v1::StyleMode to_proto(StyleMode style);
v1::OutputFormat to_proto(OutputFormat format);
void fill_skeleton(const ModelInfo& info, v1::Skeleton* out);
// Names of a frame's values in `format`.
std::vector<std::string> value_names(const ModelInfo& info, OutputFormat format);
void fill_model_detail(const ModelInfo& info, v1::ModelDetail* out);
void fill_data_source(const DataSource& source, v1::DataSource* out);
// A model's data sources and whether they all allow commercial use, on each message that
// carries them (ModelSummary, ModelDetail, SessionHeader, GenerateHeader).
template <class Message>
void fill_data_sources(const std::vector<DataSource>& sources, Message* out) {
  for (const DataSource& s : sources) fill_data_source(s, out->add_data_sources());
  out->set_commercial_use(commercial_use(sources));
}

}  // namespace motion::server
