// motion-data: inspect the data (CMU, Bandai-Namco), convert between formats, dump pose features,
// preview a clip.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <set>

#include "model/data/asf_amc.h"
#include "model/data/bvh.h"
#include "model/data/dataset.h"
#include "model/data/error.h"
#include "model/data/features.h"
#include "model/data/filmstrip.h"
#include "model/data/kinematics.h"

namespace {

using namespace motion;

bool ends_with(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

// The ASF beside an AMC: folder/SS.asf for folder/SS_TT.amc.
std::string default_asf(const std::string& amc) {
  const size_t slash = amc.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "" : amc.substr(0, slash + 1);
  const std::string base = amc.substr(dir.size());
  return dir + base.substr(0, base.find('_')) + ".asf";
}

// Reads BVH (as its release reads, from the path) or AMC (+ASF); drops the cgspeed rest frame when
// asked.
Motion read_any(const std::string& path, std::string asf, bool drop_rest_frame) {
  Motion m = ends_with(path, ".amc") ? read_asf_amc(asf.empty() ? default_asf(path) : asf, path)
                                     : read_release_bvh(path, release_of_path(path));
  if (drop_rest_frame) {
    if (m.frames < 2) throw InvalidArgument(path + ": no frame after the rest frame");
    m.values.erase(m.values.begin(), m.values.begin() + m.skeleton.channel_count());
    --m.frames;
  }
  return m;
}

// "pos XYZ rot ZYX" for a joint's channels.
std::string order_of(const Joint& j) {
  std::string pos, rot;
  for (Channel c : j.channels) (is_rotation(c) ? rot : pos) += channel_name(c)[0];
  return (pos.empty() ? "" : "pos " + pos + " ") + "rot " + rot;
}

// `release_given`: false lets an index of one release (bandai's) stand for the default mb.
int inspect(const std::string& root, const DatasetConfig& base, bool release_given, int stride) {
  const auto rows = read_index(root + "/index.tsv");
  struct Stat { int trials = 0; long frames = 0; double seconds = 0; std::set<long> fps; };
  std::map<std::string, std::map<std::string, Stat>> stats;
  std::map<std::string, std::map<std::string, int>> styles;  // release -> style -> takes
  std::map<std::string, Motion> first;  // one motion per release, for the skeleton summary
  for (const IndexRow& r : rows) {
    const Motion m = read_trial(root, r);
    Stat& s = stats[r.release][r.label];
    ++s.trials;
    s.frames += m.frames;
    s.seconds += m.frames * m.frame_time;
    s.fps.insert(std::lround(m.fps()));
    if (!r.style.empty()) ++styles[r.release][r.style];
    if (!first.count(r.release)) first.emplace(r.release, m);
  }
  fmt::print("Motion capture in {} ({} files; cgspeed rest frames and the zero frames after them dropped)\n\n", root, rows.size());
  fmt::print("{:<8} {:<15} {:>6} {:>8} {:>8} {:>5}\n", "release", "label", "trials", "frames", "seconds", "fps");
  for (const auto& [release, labels] : stats) {
    for (const auto& [label, s] : labels) {
      std::string fps;
      for (long f : s.fps) fps += (fps.empty() ? "" : ",") + std::to_string(f);
      fmt::print("{:<8} {:<15} {:>6} {:>8} {:>8.1f} {:>5}\n", release, label, s.trials, s.frames, s.seconds, fps);
    }
  }
  for (const auto& [release, counts] : styles) {
    std::string list;
    for (const auto& [style, n] : counts) list += fmt::format("{}{} {}", list.empty() ? "" : ", ", style, n);
    fmt::print("\nStyles of {} (takes): {}\n", release, list);
  }
  fmt::print("\nSkeletons (first file of each release):\n");
  for (const auto& [release, m] : first) {
    const Skeleton& sk = m.skeleton;
    int end_sites = 0;
    for (const Joint& j : sk.joints) end_sites += j.has_end_site;
    fmt::print("  {:<7} {} joints, {} end sites, {} channels/frame, root {} ({}), other joints {}, unit {:.6g} m\n", release,
               sk.joints.size(), end_sites, sk.channel_count(), sk.joints[0].name, order_of(sk.joints[0]),
               sk.joints.size() > 1 ? order_of(sk.joints[1]) : "-", sk.unit_metres);
    if (has_translation_channels(release))
      fmt::print("          as folded: the file's static root dropped, its joints' position channels made their offsets\n");
  }
  DatasetConfig config = base;
  config.data_root = root;
  if (!release_given && stats.size() == 1) config.release = stats.begin()->first;
  const Dataset ds = Dataset::load(config);
  auto frames = [](const std::vector<FeatureClip>& clips) {
    long n = 0;
    for (const FeatureClip& c : clips) n += c.frames;
    return n;
  };
  std::string labels;
  for (const auto& l : config.labels) labels += (labels.empty() ? "" : "+") + l;
  fmt::print("\nDataset: release {}, labels {}, {} fps (each resampling phase its own clip), {} features/pose\n",
             config.release, labels, config.fps, ds.layout.dim());
  int constant = 0;
  for (bool c : ds.normalizer.constant) constant += c;
  fmt::print("  {} channels constant over the train split (kept, not modelled)\n", constant);
  fmt::print("  {:<6} {:>6} {:>6} {:>8} {:>8} {:>14}\n", "split", "trials", "clips", "poses", "pairs",
             fmt::format("windows({},{})", config.window, stride));
  const struct { const char* name; const std::vector<FeatureClip>& clips; const std::vector<std::string>& trials; } splits[] = {
      {"train", ds.train, ds.train_trials}, {"valid.", ds.validation, ds.validation_trials}, {"test", ds.test, ds.test_trials}};
  for (const auto& sp : splits)
    fmt::print("  {:<6} {:>6} {:>6} {:>8} {:>8} {:>14}\n", sp.name, sp.trials.size(), sp.clips.size(), frames(sp.clips),
               ds.pairs(sp.clips).count(), ds.windows(sp.clips, stride).size());
  fmt::print("  paper: 206 walk/run clips, 257,633 poses; here {} trials, {} poses at {} fps\n", ds.rows.size(),
             frames(ds.train) + frames(ds.validation) + frames(ds.test), config.fps);
  return 0;
}

int convert(const std::string& in, const std::string& out, const std::string& asf, double fps, int phase, bool do_mirror,
            bool drop_rest_frame, int precision) {
  Motion m = read_any(in, asf, drop_rest_frame);
  if (fps > 0) m = resample(m, fps, phase);
  if (do_mirror) m = mirror(m);
  write_bvh_file(m, out, precision);
  fmt::print(stderr, "{}: {} joints, {} frames at {:.4g} fps\n", out, m.skeleton.joints.size(), m.frames, m.fps());
  return 0;
}

int features(const std::string& in, const std::string& asf, double fps, int phase, bool keep_rest_frame, const std::string& out) {
  const std::string release = release_of_path(in);
  const Motion m = read_any(in, asf, !keep_rest_frame && has_rest_frame(release));
  const FeatureLayout layout = FeatureLayout::for_skeleton(m.skeleton);
  const FeatureClip clip = to_features(layout, fps > 0 ? resample(m, fps, phase) : m);
  std::FILE* f = out.empty() ? stdout : std::fopen(out.c_str(), "w");
  if (!f) throw InvalidArgument(out + ": cannot write file");
  std::string text = "frame";
  for (const auto& n : layout.names) text += "," + n;
  text += "\n";
  for (int t = 0; t < clip.frames; ++t) {
    text += std::to_string(t);
    for (int d = 0; d < clip.dim; ++d) text += fmt::format(",{:.9g}", clip.frame(t)[d]);
    text += "\n";
  }
  std::fwrite(text.data(), 1, text.size(), f);
  if (f != stdout) std::fclose(f);
  return 0;
}

// A filmstrip of real motion drawn like motion-generate's --preview, to compare the two.
int preview(const std::string& in, const std::string& asf, double fps, int start, int frames, int every,
            const std::string& out) {
  const std::string release = release_of_path(in);
  Motion m = read_any(in, asf, has_rest_frame(release));
  if (fps > 0) m = resample(m, fps, 0);
  if (start >= m.frames)
    throw InvalidArgument(fmt::format("{}: --start {} is past its last frame ({} frames)", in, start, m.frames));
  const int n = std::min(frames, m.frames - start);
  const size_t C = m.skeleton.channel_count();
  m.values = std::vector<double>(m.values.begin() + start * C, m.values.begin() + (start + n) * C);
  m.frames = n;
  std::vector<std::string> names;
  std::vector<int> parents;
  for (const Joint& j : m.skeleton.joints) {
    names.push_back(j.name);
    parents.push_back(j.parent);
  }
  write_filmstrip(out, {{in, joint_positions(m), n}}, names, parents, every);
  fmt::print("wrote {} frames ({} to {}) of {} to {}\n", n, start, start + n - 1, in, out);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"motion-data: inspect motion capture (CMU, Bandai-Namco), convert BVH and ASF/AMC, dump pose features"};
  app.require_subcommand(1);

  auto* ins = app.add_subcommand("inspect", "per-label statistics, skeletons, and the dataset at the model's fps");
  std::string root = "../shared/data/cmu";
  DatasetConfig config;
  int stride = 0;
  ins->add_option("root", root, "folder holding index.tsv")->capture_default_str();
  ins->add_option("--release", config.release, "dataset release (mb, daz, other, asfamc, bandai; an index of one release: it)")
      ->capture_default_str();
  ins->add_option("--labels", config.labels, "dataset labels")->delimiter(',')->capture_default_str();
  ins->add_option("--fps", config.fps, "model fps")->capture_default_str();
  ins->add_option("--window", config.window, "evaluation window, frames")->capture_default_str();
  ins->add_option("--stride", stride, "window stride, frames (default: half the window)");
  ins->add_option("--seed", config.split_seed, "split seed")->capture_default_str();
  ins->add_option("--validation-fraction", config.validation_fraction, "share of each label's trials in validation")
      ->check(CLI::Range(0.0, 0.9))->capture_default_str();

  auto* conv = app.add_subcommand("convert", "AMC+ASF -> BVH, or BVH -> BVH resampled and/or mirrored");
  std::string in, out, asf;
  double fps = 0;
  int phase = 0, precision = 9;
  bool do_mirror = false, drop_rest = false, keep_rest = false;
  conv->add_option("input", in, "BVH or AMC file")->required();
  conv->add_option("output", out, "BVH file to write")->required();
  conv->add_option("--asf", asf, "ASF skeleton of an AMC (default: SS.asf beside SS_TT.amc)");
  conv->add_option("--fps", fps, "resample to this fps (quaternion slerp)");
  conv->add_option("--phase", phase, "first source frame when resampling")->capture_default_str();
  conv->add_flag("--mirror", do_mirror, "mirror left/right");
  conv->add_flag("--drop-rest-frame", drop_rest, "drop the first frame (the cgspeed T-pose)");
  conv->add_option("--precision", precision, "significant digits of the values")->capture_default_str();

  auto* feat = app.add_subcommand("features", "a trial's pose vectors as CSV with a header naming each channel");
  std::string out_csv;
  double feat_fps = 30;
  feat->add_option("input", in, "BVH or AMC file")->required();
  feat->add_option("--asf", asf, "ASF skeleton of an AMC (default: SS.asf beside SS_TT.amc)");
  feat->add_option("--fps", feat_fps, "resample to this fps first (0: the file's own)")->capture_default_str();
  feat->add_option("--phase", phase, "first source frame when resampling")->capture_default_str();
  feat->add_flag("--keep-rest-frame", keep_rest, "keep the first frame of mb/daz files");
  feat->add_option("-o,--output", out_csv, "CSV file (default: stdout)");

  auto* prev = app.add_subcommand("preview", "a filmstrip PNG of a clip (side view, every k-th frame)");
  std::string png;
  double preview_fps = 30;
  int start = 0, preview_frames = 300, every = 10;
  prev->add_option("input", in, "BVH or AMC file")->required();
  prev->add_option("output", png, "PNG file to write")->required();
  prev->add_option("--asf", asf, "ASF skeleton of an AMC (default: SS.asf beside SS_TT.amc)");
  prev->add_option("--fps", preview_fps, "resample to this fps first (0: the file's own)")->capture_default_str();
  prev->add_option("--start", start, "first frame")->check(CLI::NonNegativeNumber)->capture_default_str();
  prev->add_option("--frames", preview_frames, "frames from --start")->check(CLI::Range(1, 100000))->capture_default_str();
  prev->add_option("--every", every, "draw every k-th frame")->check(CLI::Range(1, 1000))->capture_default_str();

  CLI11_PARSE(app, argc, argv);
  try {
    if (*ins) return inspect(root, config, ins->count("--release") > 0, stride > 0 ? stride : std::max(1, config.window / 2));
    if (*conv) return convert(in, out, asf, fps, phase, do_mirror, drop_rest, precision);
    if (*feat) return features(in, asf, feat_fps, phase, keep_rest, out_csv);
    if (*prev) return preview(in, asf, preview_fps, start, preview_frames, every, png);
  } catch (const NotFound& e) {
    fmt::print(stderr, "motion-data: not found: {}\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    fmt::print(stderr, "motion-data: {}\n", e.what());
    return 2;
  }
  return 0;
}
