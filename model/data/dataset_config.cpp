#include "model/data/dataset.h"

namespace motion {

const std::vector<Knob<DatasetConfig>>& dataset_knobs() {
  using C = DatasetConfig;
  static const std::vector<Knob<C>> table = {
      knob("data_root", &C::data_root,
           "folder holding index.tsv (default: the release's folder, bandai/ or cmu/, of $MOTION_DATA_DIR "
           "or ../shared/data); with --resume or --from: where the run's data are now (they must be the "
           "same data)")
          .with_flag("--data"),
      knob("index_path", &C::index_path, "index file (empty: DATA/index.tsv)").run_scope(),
      knob("release", &C::release, "data release (mb, daz, asfamc, other, bandai)").run_scope(),
      knob("labels", &C::labels, "labels trained on, comma-separated (empty: every label)").run_scope(),
      knob("fps", &C::fps, "model frame rate").run_scope().range(0, 240, "(]"),
      knob("test_fraction", &C::test_fraction, "share of each label's trials held out for test").run_scope(),
      knob("validation_fraction", &C::validation_fraction,
           "share of each label's trials held out for validation, after test's").run_scope(),
      knob("test_subjects", &C::test_subjects, "subjects whose trials all go to test").run_scope(),
      knob("validation_subjects", &C::validation_subjects, "subjects whose trials all go to validation")
          .run_scope(),
      knob("exclude_subjects", &C::exclude_subjects, "subjects left out of every split").run_scope(),
      knob("split_seed", &C::split_seed, "seed of the trial split").run_scope(),
      knob("mirror", &C::mirror, "add mirrored training clips (true/false)").run_scope(),
      knob("rotation", &C::rotation, "joint rotation features: euler | 6d").run_scope().one_of({"euler", "6d"}),
      knob("std_floor", &C::std_floor, "smallest normaliser std, in feature units").run_scope(),
      knob("window", &C::window, "evaluation window length in frames").run_scope(),
  };
  return table;
}

void to_json(nlohmann::json& j, const DatasetConfig& c) { j = knobs_to_json(dataset_knobs(), c); }

void from_json(const nlohmann::json& j, DatasetConfig& c) { knobs_from_json(dataset_knobs(), j, c, "data"); }

}  // namespace motion
