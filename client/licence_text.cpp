#include "client/licence_text.h"

#include <fmt/format.h>

#include <algorithm>
#include <vector>

namespace motion::client {

static std::string licence_of(const v1::DataSource& s) {
  return s.commercial_use() ? s.licence() : s.licence() + " (non-commercial)";
}

std::string licence_column(const DataSources& sources) {
  if (sources.empty()) return "unknown";
  std::vector<std::string> licences;  // once each: several releases may share one licence
  for (const auto& s : sources)
    if (std::find(licences.begin(), licences.end(), licence_of(s)) == licences.end())
      licences.push_back(licence_of(s));
  std::string out;
  for (const auto& l : licences) out += (out.empty() ? "" : ", ") + l;
  return out;
}

std::string data_source_lines(const DataSources& sources, bool commercial_use) {
  if (sources.empty()) return "data: unknown (the server does not say)\n";
  std::string out = fmt::format("data (commercial use {}):\n", commercial_use ? "allowed" : "NOT allowed");
  for (const auto& s : sources)
    out += fmt::format("  {}: {}, {}\n    licence: {}\n    attribution: {}\n", s.release(), s.dataset(),
                       s.description(), licence_of(s), s.attribution());
  return out;
}

std::string non_commercial_notice(const std::string& version, const DataSources& sources,
                                  bool commercial_use) {
  if (sources.empty() || commercial_use) return "";
  std::string terms;
  for (const auto& s : sources)
    if (!s.commercial_use())
      terms += fmt::format("{}{} ({}; attribution: \"{}\")", terms.empty() ? "" : ", ", s.dataset(),
                           s.licence(), s.attribution());
  return fmt::format("motionctl: model {} is for NON-COMMERCIAL use only: trained on {}\n", version, terms);
}

}  // namespace motion::client
