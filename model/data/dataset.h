#pragma once
// The training and evaluation set: index.tsv rows selected by release and label, split by
// trial (stratified by label, deterministic from a seed), as feature clips at the model's fps.
#include <cstdint>
#include <string>
#include <vector>

#include "model/data/config_knobs.h"
#include "model/data/features.h"

namespace motion {

struct IndexRow {
  std::string trial, release, file, skeleton, label, description;
  std::string style;                       // from a description ending ", NAME style" (bandai's), else empty
  int frames = 0;
};
// Reads index.tsv; file paths stay relative to the index's folder. Throws ParseError.
std::vector<IndexRow> read_index(const std::string& index_path);
// The subject a trial belongs to: its name's part before the first '_' (CMU "35_01": 35). A
// bandai take names no performer; its part before '_' is its set ("dataset-2_walk_elderly_001":
// dataset-2), so a bandai subject is one of the two sets.
std::string subject_of(const std::string& trial);

// Metres per file unit of a release (docs/DATA.md): mb, other and asfamc use CMU's ASF unit
// (0.0254 / 0.45 m, about 5.644 cm); daz and bandai are in centimetres. NotFound for an unknown
// release.
double release_unit_metres(const std::string& release);
// The release a path belongs to, from its folder (".../mb/...", ".../bandai/...") or extension
// (.amc: asfamc); empty when it cannot tell.
std::string release_of_path(const std::string& path);
// True for the cgspeed conversions (mb, daz), whose first frame is a rest pose, not motion.
bool has_rest_frame(const std::string& release);
// True for bandai, whose every joint's position channels replace its OFFSET under a static root:
// its files are read through fold_translation_channels (bvh.h). Other releases' BVH are read as
// they are.
bool has_translation_channels(const std::string& release);
// A BVH file of `release` in its unit, folded when has_translation_channels; an empty release
// (release_of_path could not tell) reads it as it is, in centimetres.
Motion read_release_bvh(const std::string& path, const std::string& release);
// Reads one index row (BVH or ASF+AMC under data_root) as read_release_bvh does; drops the
// cgspeed rest frame when `drop_rest_frame`, and any all-zero frames right after it.
Motion read_trial(const std::string& data_root, const IndexRow& row, bool drop_rest_frame = true);

struct DatasetConfig {
  std::string data_root;                   // folder holding index.tsv (../shared/data/cmu or .../bandai)
  std::string index_path;                  // empty: data_root/index.tsv
  std::string release = "mb";
  std::vector<std::string> labels = {"walk", "run"};  // empty: every label of the release
  double fps = 30;
  double test_fraction = 0.2;
  double validation_fraction = 0;          // of each label's trials, after test's share
  std::vector<std::string> test_subjects, validation_subjects;  // whole subjects held out ("35")
  std::vector<std::string> exclude_subjects;  // subjects left out of every split (03: uneven terrain)
  uint64_t split_seed = 1;
  bool mirror = false;                     // add mirrored copies of training clips
  std::string rotation = "euler";          // joint rotation features: euler | 6d (features.h)
  float std_floor = 0.05f;                 // in feature units (radians, file units)
  int window = 60;                         // evaluation window length in frames
};
// The [data] table's knobs (config_knobs.h); data_root may change on --resume, the rest may not.
const std::vector<Knob<DatasetConfig>>& dataset_knobs();
void to_json(nlohmann::json& j, const DatasetConfig& c);
void from_json(const nlohmann::json& j, DatasetConfig& c);  // missing keys keep their defaults
// Trials of test_subjects / validation_subjects (subject_of) go to that split whole. Of the
// rest, per label, round(test_fraction * trials) go to test and then
// round(validation_fraction * trials) to validation (at least one each when its fraction is
// positive and the label has trials to spare, never all of them), chosen by one seeded shuffle of
// the sorted trial names: test is the same with or without a validation split, so adding one
// never moves a model's test trials into training.

struct Dataset {
  DatasetConfig config;
  FeatureLayout layout;
  Normalizer normalizer;                   // fit on the train split
  std::vector<FeatureClip> train, validation, test;  // raw features; each resampling phase its own clip
  std::vector<std::string> train_trials, validation_trials, test_trials;  // sorted
  std::vector<IndexRow> rows;              // the selected index rows

  static Dataset load(const DatasetConfig& config);  // throws ParseError / NotFound
  // Consecutive pairs (x_t, x_t+1) of normalised features from a split; each pair also carries
  // x_t-1 (equal to x_t at a clip's first frame).
  struct Pairs { int dim = 0; std::vector<float> prev, cur, next; size_t count() const; };
  // Clips of fewer than two frames yield no pairs.
  Pairs pairs(const std::vector<FeatureClip>& split) const;
  // Fixed-length windows (config.window frames) of raw features starting every `stride` frames
  // of each clip; a clip shorter than the window gives one window padded with its last pose.
  std::vector<FeatureClip> windows(const std::vector<FeatureClip>& split, int stride) const;
};

}  // namespace motion
