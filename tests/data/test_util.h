#pragma once
// Helpers shared by the data tests.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "model/data/kinematics.h"
#include "model/data/skeleton.h"

namespace motion::test {

inline const std::string kCmu = MOTION_DATA_DIR "/cmu";
inline const std::string kBandai = MOTION_DATA_DIR "/bandai";

// index.tsv's data rows (of the data root `root`) split at tabs, read with nothing but getline, so
// tests count what the data holds today (it grows) independently of read_index.
inline std::vector<std::vector<std::string>> raw_index_rows(const std::string& root = kCmu) {
  std::ifstream in(root + "/index.tsv");
  std::vector<std::vector<std::string>> rows;
  std::string line;
  for (bool header = true; std::getline(in, line); header = false) {
    if (header || line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream cells_in(line);
    for (std::string cell; std::getline(cells_in, cell, '\t');) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}
// Rows of index.tsv whose column `column` (0 trial, 1 release, 5 label) equals `value`, and
// optionally whose release (column 1) is `release` too.
inline int raw_index_count(int column, const std::string& value, const std::string& release = "",
                           const std::string& root = kCmu) {
  int n = 0;
  for (const auto& r : raw_index_rows(root))
    n += r.size() > 5 && r[column] == value && (release.empty() || r[1] == release);
  return n;
}

// Largest distance between corresponding joints of two frames x joints x 3 position arrays.
inline double max_joint_distance(const std::vector<double>& a, const std::vector<double>& b) {
  double worst = 0;
  for (size_t i = 0; i + 2 < a.size(); i += 3)
    worst = std::fmax(worst, std::sqrt((a[i] - b[i]) * (a[i] - b[i]) + (a[i + 1] - b[i + 1]) * (a[i + 1] - b[i + 1]) +
                                       (a[i + 2] - b[i + 2]) * (a[i + 2] - b[i + 2])));
  return worst;
}

// Largest distance (m), over all frames, between a joint of `folded` and the joint of that name in
// `raw` (infinite when `raw` has no such joint).
inline double fk_distance_by_name(const Motion& raw, const Motion& folded) {
  const std::vector<double> a = joint_positions(raw), b = joint_positions(folded);
  const size_t na = raw.skeleton.joints.size(), nb = folded.skeleton.joints.size();
  double worst = 0;
  for (int f = 0; f < folded.frames; ++f)
    for (size_t j = 0; j < nb; ++j) {
      const int r = raw.skeleton.find(folded.skeleton.joints[j].name);
      if (r < 0) return INFINITY;
      const double* p = &a[(f * na + r) * 3];
      const double* q = &b[(f * nb + j) * 3];
      worst = std::max(worst, std::hypot(p[0] - q[0], p[1] - q[1], p[2] - q[2]));
    }
  return worst;
}

// A bandai-shaped rig (static root, Hips, a two-bone leg; six channels each, 24 values per frame)
// with `frames` as its value lines.
inline std::string six_channel_bvh(const std::vector<std::string>& frames) {
  const std::string six = "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
  std::string s = "HIERARCHY\nROOT joint_Root\n{\n  OFFSET 0 0 0\n  " + six + "  JOINT Hips\n  {\n    OFFSET 0 93 -3\n    " +
                  six + "    JOINT Leg\n    {\n      OFFSET 0 -40 0\n      " + six +
                  "      JOINT Shin\n      {\n        OFFSET 0 -45 0\n        " + six +
                  "        End Site\n        {\n          OFFSET 0 -8 0\n        }\n      }\n    }\n  }\n}\n"
                  "MOTION\nFrames: " + std::to_string(frames.size()) + "\nFrame Time: 0.0333333\n";
  for (const std::string& f : frames) s += f + "\n";
  return s;
}

// A small BVH: root with 6 channels, a chain of two joints (ZXY), an End Site.
inline const char* kTinyBvh =
    "HIERARCHY\n"
    "ROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
    "  JOINT LeftLeg\n  {\n    OFFSET 1 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    End Site\n    {\n      OFFSET 0 -2 0\n    }\n  }\n"
    "  JOINT RightLeg\n  {\n    OFFSET -1 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    End Site\n    {\n      OFFSET 0 -2 0\n    }\n  }\n}\n"
    "MOTION\nFrames:\t2\nFrame Time:\t.0083333\n"
    "0 10 0 0 0 0 90 0 0 0 0 0\n"
    "+1.5 1e1 -2.5E-1 4.59838e-15 90 0 0 90 0 -10 20 30\n";

}  // namespace motion::test
