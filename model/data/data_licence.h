#pragma once
// Where each data release comes from and under which licence: the one table every model's
// manifest, the server's model listings and the clients take a model's terms from. Torch-free
// and JSON-free: generator.h's ModelInfo carries these.
#include <string>
#include <vector>

namespace motion {

struct DataSource {
  std::string release;      // the index.tsv release: mb, daz, asfamc, other, bandai
  std::string dataset;      // the data set it belongs to
  std::string licence;      // an SPDX id where one exists ("CC-BY-NC-4.0")
  bool commercial_use = false;
  std::string attribution;  // the text the licence asks users to show
  std::string description;  // which part of the data set, in words (no URLs)
};

// The source of `release`. Throws InvalidArgument naming it and the known releases.
const DataSource& data_source(const std::string& release);

// A model may commercially be used only if every source it was trained on allows it; a model
// that names no source is not.
bool commercial_use(const std::vector<DataSource>& sources);

// What a file made by a model says of its terms (a glTF asset.copyright): each source's data
// set, licence and attribution, "Non-commercial use only." first when a source forbids it;
// "" without sources.
std::string licence_notice(const std::vector<DataSource>& sources);

}  // namespace motion
