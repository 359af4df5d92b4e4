#include "model/data/data_licence.h"

#include <algorithm>
#include <map>

#include "model/data/error.h"

namespace motion {
namespace {

// The terms as the data's own licence files state them (/work/shared/data/README.md,
// cmu/LICENSE-CMU.txt, bandai/LICENSE-CC-BY-NC-4.0.txt).
DataSource cmu(const std::string& release, const std::string& description) {
  return {release,
          "CMU Graphics Lab Motion Capture Database",
          "CMU-mocap (free for research and commercial use)",
          true,
          "The data used in this project was obtained from mocap.cs.cmu.edu. The database was "
          "created with funding from NSF EIA-0196217.",
          description};
}

const std::map<std::string, DataSource>& sources() {
  static const std::map<std::string, DataSource> table = {
      {"mb", cmu("mb", "the trials in B. Hahne's (cgspeed) Motionbuilder-friendly BVH conversion")},
      {"daz", cmu("daz", "the trials in B. Hahne's (cgspeed) Daz-friendly BVH conversion")},
      {"asfamc", cmu("asfamc", "the trials in CMU's original ASF/AMC files")},
      {"other", cmu("other", "the trials in a third BVH conversion (ASF bone names, 30 fps)")},
      {"bandai",
       {"bandai", "Bandai-Namco Research Motion Dataset", "CC-BY-NC-4.0", false,
        "Bandai-Namco-Research-Motiondataset, Bandai Namco Research Inc.",
        "the locomotion takes (walk, run, turns, dash) of Bandai-Namco-Research-Motiondataset-1 "
        "and -2, performed in styles"}},
  };
  return table;
}

}  // namespace

const DataSource& data_source(const std::string& release) {
  const auto& table = sources();
  const auto it = table.find(release);
  if (it != table.end()) return it->second;
  std::string known;
  for (const auto& [name, source] : table) known += (known.empty() ? "" : ", ") + name;
  throw InvalidArgument("data release '" + release + "' has no known source and licence (known: " +
                        known + "; model/data/data_licence.cpp)");
}

bool commercial_use(const std::vector<DataSource>& sources) {
  return !sources.empty() &&
         std::all_of(sources.begin(), sources.end(), [](const DataSource& s) { return s.commercial_use; });
}

std::string licence_notice(const std::vector<DataSource>& sources) {
  if (sources.empty()) return "";
  std::string text = commercial_use(sources) ? "" : "Non-commercial use only. ";
  for (const DataSource& s : sources) {
    text += "Trained on " + s.dataset + " (" + s.release + "), licence " + s.licence + ".";
    if (!s.attribution.empty()) text += " " + s.attribution;
    if (&s != &sources.back()) text += " ";
  }
  return text;
}

}  // namespace motion
