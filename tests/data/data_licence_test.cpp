// The data sources table: every release of the data folder has a source and licence, CMU's allow
// commercial use and Bandai-Namco's do not, and an unknown release is refused by name.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>

#include "model/data/data_licence.h"
#include "model/data/error.h"

namespace motion {
namespace {

// The release column of each index.tsv under the data folder.
std::set<std::string> releases_in(const std::string& index) {
  std::ifstream in(index);
  std::set<std::string> out;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string trial, release;
    if (std::getline(row, trial, '\t') && std::getline(row, release, '\t')) out.insert(release);
  }
  return out;
}

TEST(DataLicence, EveryReleaseOfTheDataHasASource) {
  std::set<std::string> releases;
  for (const char* set : {"cmu", "bandai"}) releases.merge(releases_in(std::string(MOTION_DATA_DIR) + "/" + set + "/index.tsv"));
  ASSERT_GE(releases.size(), 4u);  // mb, daz, asfamc, other (and bandai once its data are here)
  for (const std::string& release : releases) {
    const DataSource& s = data_source(release);
    EXPECT_EQ(s.release, release);
    EXPECT_FALSE(s.dataset.empty() || s.licence.empty() || s.attribution.empty() || s.description.empty()) << release;
    EXPECT_EQ(s.description.find("://"), std::string::npos) << release;
  }
}

TEST(DataLicence, CmuAllowsCommercialUseBandaiDoesNot) {
  for (const char* cmu : {"mb", "daz", "asfamc", "other"}) {
    const DataSource& s = data_source(cmu);
    EXPECT_TRUE(s.commercial_use) << cmu;
    EXPECT_EQ(s.dataset, "CMU Graphics Lab Motion Capture Database");
    EXPECT_EQ(s.attribution, "The data used in this project was obtained from mocap.cs.cmu.edu. The database "
                             "was created with funding from NSF EIA-0196217.");
  }
  const DataSource& bandai = data_source("bandai");
  EXPECT_FALSE(bandai.commercial_use);
  EXPECT_EQ(bandai.licence, "CC-BY-NC-4.0");
  EXPECT_EQ(bandai.attribution, "Bandai-Namco-Research-Motiondataset, Bandai Namco Research Inc.");
  // A model's commercial use: every source must allow it, and a model naming none is not fit.
  EXPECT_TRUE(commercial_use({data_source("daz")}));
  EXPECT_TRUE(commercial_use({data_source("daz"), data_source("mb")}));
  EXPECT_FALSE(commercial_use({data_source("daz"), bandai}));
  EXPECT_FALSE(commercial_use({}));
}

TEST(DataLicence, UnknownReleaseNamesItAndTheKnownOnes) {
  try {
    data_source("kinect");
    ADD_FAILURE() << "accepted";
  } catch (const InvalidArgument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("'kinect'"), std::string::npos) << message;
    EXPECT_NE(message.find("asfamc, bandai, daz, mb, other"), std::string::npos) << message;
  }
}

}  // namespace
}  // namespace motion
