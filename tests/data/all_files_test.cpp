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
  // Every row of the file was read, release by release (the data grows; count it, don't pin it).
  EXPECT_EQ(rows.size(), test::raw_index_rows().size());
  for (const char* release : {"mb", "daz", "asfamc", "other"}) {
    EXPECT_GT(per_release[release], 0) << release;
    EXPECT_EQ(per_release[release], test::raw_index_count(1, release)) << release;
  }
}

}  // namespace
}  // namespace motion
