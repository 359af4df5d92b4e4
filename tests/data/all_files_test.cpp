// Every file listed in index.tsv parses, with the frame count the index states.
#include <gtest/gtest.h>

#include "model/data/dataset.h"
#include "test_util.h"

namespace motion {
namespace {

TEST(AllFiles, EveryIndexedFileParses) {
  const auto rows = read_index(test::kCmu + "/index.tsv");
  ASSERT_FALSE(rows.empty());
  std::map<std::string, int> per_release;
  for (const IndexRow& r : rows) {
    SCOPED_TRACE(r.file);
    const Motion m = read_trial(test::kCmu, r, false);
    EXPECT_EQ(m.frames, r.frames);
    EXPECT_EQ(m.values.size(), static_cast<size_t>(m.frames) * m.skeleton.channel_count());
    const size_t joints = r.release == "daz" ? 43 : 31;
    EXPECT_EQ(m.skeleton.joints.size(), joints);
    ++per_release[r.release];
  }
  EXPECT_EQ(per_release["mb"], 98);
  EXPECT_EQ(per_release["daz"], 60);
  EXPECT_EQ(per_release["asfamc"], 13);
  EXPECT_EQ(per_release["other"], 2);
}

}  // namespace
}  // namespace motion
