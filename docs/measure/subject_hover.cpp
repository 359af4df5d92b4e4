// Median hover per subject of a release's walk and run trials, drawn with each trial's own
// skeleton (as the file holds it) and with the feature pipeline's one skeleton (what a model
// learns); docs/MODEL.md "Data measurements behind the recipes". Build and run from the
// checkout:
//   g++ -std=c++17 -O1 -I. docs/measure/subject_hover.cpp model/eval/motion_metrics.cpp
//       model/data/*.cpp -lpng -o /tmp/subject_hover && /tmp/subject_hover ../shared/data/cmu mb
#include <cstdio>
#include <algorithm>
#include <map>
#include "model/data/dataset.h"
#include "model/data/features.h"
#include "model/eval/motion_metrics.h"
using namespace motion; using namespace motion::eval;
int main(int argc, char** argv){
  DatasetConfig c; c.data_root = argc > 1 ? argv[1] : "../shared/data/cmu"; c.release = argc > 2 ? argv[2] : "mb";
  const Dataset ds=Dataset::load(c); const BodyPoints bp=body_points_for(ds.layout.skeleton);
  std::vector<BodyTrack> orig, feat;
  for (const auto& r : ds.rows) orig.push_back(body_track(resample(read_trial(c.data_root, r), 30, 0)));
  std::map<std::string, size_t> by;  // trial -> its clip in feat (train clips, then test clips)
  for (const auto* split : {&ds.train, &ds.test})
    for (const auto& clip : *split)
      if (clip.phase == 0) {
        by[clip.trial] = feat.size();
        feat.push_back(body_track(from_features(ds.layout, clip, 1.0 / 30)));
      }
  Ground go = estimate_ground(orig, bp), gf = estimate_ground(feat, bp);
  std::map<std::string, std::vector<double>> subj_o, subj_f;
  for (size_t i = 0; i < ds.rows.size(); ++i) {
    const auto mo = measure(orig[i], bp, go, {}), mf = measure(feat[by.at(ds.rows[i].trial)], bp, gf, {});
    const std::string s = ds.rows[i].trial.substr(0,2);
    subj_o[s].push_back(mo.scalars.at("hover_m")); subj_f[s].push_back(mf.scalars.at("hover_m"));
  }
  auto med=[](std::vector<double> v){std::sort(v.begin(),v.end()); return v[v.size()/2];};
  for (auto& [s,v] : subj_o) std::printf("subject %s trials %zu hover own skeleton %.3f, one skeleton (features) %.3f\n", s.c_str(), v.size(), med(v), med(subj_f[s]));
}
