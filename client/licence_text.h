#pragma once
// How motionctl shows what a model was trained on and whether it may be used commercially
// (motion.v1 DataSource). A server older than these fields sends no data sources: "unknown".
#include <string>

#include <google/protobuf/repeated_ptr_field.h>

#include "motion/v1/motion.pb.h"

namespace motion::client {

using DataSources = google::protobuf::RepeatedPtrField<v1::DataSource>;

// The listing's licence column: each source's licence, "(non-commercial)" after each that
// forbids commercial use; "unknown" without sources.
std::string licence_column(const DataSources& sources);
// Lines describing each source (dataset, licence, attribution) for `models get`.
std::string data_source_lines(const DataSources& sources, bool commercial_use);
// The one-line notice stream and generate print on stderr before using a non-commercial model;
// "" for a model that may be used commercially or names no sources.
std::string non_commercial_notice(const std::string& version, const DataSources& sources,
                                  bool commercial_use);

}  // namespace motion::client
