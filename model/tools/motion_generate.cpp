// motion-generate: N clips of generated motion as BVH files (no server), an optional filmstrip
// preview, and the long-rollout freeze/explode check of the shipped-model bar.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <random>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "model/data/bvh.h"
#include "model/data/error.h"
#include "model/data/kinematics.h"
#include "model/data/filmstrip.h"
#include "model/generate/engine.h"
#include "model/generate/generator.h"
#include "model/generate/rollout_check.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  CLI::App app{"Generate motion with a trained model: BVH files, a filmstrip, rollout checks"};
  std::string model_dir, out_dir, preview, style_name = "default", seed_trial, seed_labels;
  int count = 1, frames = 300, threads = 1, preview_every = 10, seed_frame = -1;
  uint64_t seed = 1;
  float noise = 1;
  bool check = false;
  app.add_option("--model", model_dir, "checkpoint directory")->required();
  app.add_option("--count", count, "number of sequences")->check(CLI::Range(1, 10000));
  app.add_option("--frames", frames, "frames per sequence, the seed pose first")->check(CLI::Range(1, 10000000));
  app.add_option("--out", out_dir, "folder for gen_NNN.bvh");
  app.add_option("--seed", seed, "random seed (sequence i uses seed + i)");
  app.add_option("--noise", noise, "temperature on the latent sample")->check(CLI::Range(0.0, 10.0));
  app.add_option("--style", style_name, "style input: ones | current | default (the model's)")
      ->check(CLI::IsMember({"ones", "current", "default"}));
  app.add_option("--seed-trial", seed_trial, "start every sequence from this seed trial");
  app.add_option("--seed-frame", seed_frame, "frame of --seed-trial (default: random)");
  app.add_option("--seed-label", seed_labels, "comma-separated labels (walk,run): sequence i starts "
                 "from a random seed trial of label i mod n");
  app.add_option("--preview", preview, "write a filmstrip PNG of the sequences");
  app.add_option("--preview-every", preview_every, "filmstrip: every k-th frame")->check(CLI::Range(1, 1000));
  app.add_option("--threads", threads, "intra-op threads")->check(CLI::Range(1, 256));
  app.add_flag("--check", check, "roll out --frames frames from every test seed and report the "
               "freeze/explode bounds as JSON (exit 1 when they fail)");
  std::string engine_flag = "native";
  app.add_option("--engine", engine_flag, "native (the engine the server runs) | torch (libtorch)");
  bool no_filters = false;
  app.add_flag("--no-filters", no_filters, "without the model's filters: the network alone");
  bool no_joint_limits = false;
  // Steering a control model (model.control): a turn of the target heading at a time, a speed.
  std::optional<double> turn_deg, speed;
  double turn_at = 0;
  app.add_option("--turn", turn_deg, "control models: turn the target heading by DEG (about the up axis, "
                                     "as the model's heading) from the start's, at --turn-at")
      ->check(CLI::Range(-720.0, 720.0));
  app.add_option("--turn-at", turn_at, "seconds into the sequence of --turn (default 0)")->check(CLI::Range(0.0, 1e6));
  app.add_option("--speed", speed, "control models: target root speed, m/s (default: the seed label's median)")
      ->check(CLI::Range(0.0, 20.0));
  app.add_flag("--no-joint-limits", no_joint_limits,
               "do not clamp channels to the training range (to see what the raw model does)");
  CLI11_PARSE(app, argc, argv);

  try {
    const motion::Engine engine = motion::parse_engine(engine_flag);
    // Unset: the model's default style.
    std::optional<motion::StyleMode> requested_style;
    if (style_name != "default")
      requested_style = style_name == "ones" ? motion::StyleMode::kOnes : motion::StyleMode::kCurrent;
    if (check) {
      motion::RolloutOptions o;
      o.frames = frames;
      o.tail = std::min(1000, frames);
      o.noise_scale = noise;
      o.style = requested_style;
      o.rng_seed = seed;
      o.joint_limits = !no_joint_limits;
      o.filters = !no_filters;
      o.engine = engine;
      const motion::RolloutReport report = motion::check_rollouts(model_dir, o, threads);
      nlohmann::json j = {{"real_speed", report.real_speed}, {"real_label_speed", report.real_label_speed},
                          {"real_drift", report.real_drift},
                          {"real_root_speed", report.real_root_speed}, {"real_turn_rate", report.real_turn_rate},
                          {"real_root_height_min", report.real_root_height_min},
                          {"real_root_height_max", report.real_root_height_max},
                          {"real_foot_height", report.real_foot_height},
                          {"pass", report.pass()},
                          {"frames", frames}, {"joint_limits", !no_joint_limits},
                          {"filters", !no_filters}, {"engine", motion::engine_name(engine)},
                          {"style", report.style == motion::StyleMode::kOnes ? "ones" : "current"}};
      for (const auto& r : report.results)
        j["rollouts"].push_back({{"trial", r.trial}, {"label", r.label}, {"tail_speed", r.tail_speed},
                                 {"tail_drift", r.tail_drift}, {"tail_root_speed", r.tail_root_speed},
                                 {"tail_turn_rate", r.tail_turn_rate},
                                 {"tail_root_height", r.tail_root_height},
                                 {"tail_foot_height", r.tail_foot_height},
                                 {"frozen", r.frozen}, {"exploded", r.exploded}, {"finite", r.finite},
                                 {"worst_channel", r.worst_channel}, {"worst_excess", r.worst_excess}});
      std::cout << j.dump(1) << "\n";
      return report.pass() ? 0 : 1;
    }
    const auto generator = motion::load_engine(engine, model_dir, threads, !no_joint_limits, !no_filters);
    const motion::ModelInfo& info = generator->info();
    const motion::StyleMode style = requested_style.value_or(info.default_style);
    if (out_dir.empty() && preview.empty()) throw motion::InvalidArgument("give --out and/or --preview");
    std::vector<std::string> labels;
    for (size_t a = 0; !seed_labels.empty() && a <= seed_labels.size();) {
      const size_t b = std::min(seed_labels.find(',', a), seed_labels.size());
      labels.push_back(seed_labels.substr(a, b - a));
      a = b + 1;
    }
    std::vector<motion::SessionState> states;
    for (int i = 0; i < count; ++i) {
      motion::Seed s;
      std::mt19937_64 pick(seed + i);
      if (!seed_trial.empty()) {
        s.kind = motion::Seed::Kind::kDataset;
        s.trial = seed_trial;
        s.frame = seed_frame;
      } else if (!labels.empty()) {
        std::vector<size_t> match;
        for (size_t t = 0; t < info.seed_trials.size(); ++t)
          if (info.seed_trial_labels[t] == labels[i % labels.size()]) match.push_back(t);
        if (match.empty()) throw motion::NotFound("no seed trial has label '" + labels[i % labels.size()] + "'");
        const size_t t = match[std::uniform_int_distribution<size_t>(0, match.size() - 1)(pick)];
        s.kind = motion::Seed::Kind::kDataset;
        s.trial = info.seed_trials[t];
        s.frame = seed_frame;
      }
      if (s.kind == motion::Seed::Kind::kDataset && s.frame < 0) {
        size_t t = 0;
        while (t < info.seed_trials.size() && info.seed_trials[t] != s.trial) ++t;
        const int n = t < info.seed_trials.size() ? info.seed_trial_frames[t] : 1;
        s.frame = std::uniform_int_distribution<int>(0, n - 1)(pick);
      }
      states.push_back(generator->start(s, seed + i, noise, style, motion::OutputFormat::kChannels));
    }
    const bool steered = turn_deg || speed;
    if (steered && !info.control)
      throw motion::InvalidArgument(model_dir + " takes no control (model.control is off): --turn and --speed need one");
    std::vector<double> start_heading;
    for (motion::SessionState& s : states) {
      start_heading.push_back(s.heading);
      if (speed) s.control.speed = *speed;
    }
    const int turn_frame = static_cast<int>(std::lround(turn_at * info.fps));
    const size_t C = info.channel_names.size();
    std::vector<std::vector<float>> clips(count);
    for (int i = 0; i < count; ++i) clips[i] = generator->output(states[i]);
    std::vector<motion::SessionState*> batch;
    for (auto& s : states) batch.push_back(&s);
    std::vector<std::vector<float>> out;
    for (int f = 1; f < frames; ++f) {
      if (turn_deg && f == std::max(1, turn_frame))
        for (int i = 0; i < count; ++i) states[i].control.heading = start_heading[i] + *turn_deg * M_PI / 180;
      generator->step(batch, out);
      for (int i = 0; i < count; ++i) clips[i].insert(clips[i].end(), out[i].begin(), out[i].end());
    }
    std::vector<motion::FilmstripRow> rows;
    if (!out_dir.empty()) fs::create_directories(out_dir);
    for (int i = 0; i < count; ++i) {
      std::string text = info.bvh_hierarchy;
      text += fmt::format("MOTION\nFrames: {}\nFrame Time: {:.9g}\n", frames, 1.0 / info.fps);
      for (int f = 0; f < frames; ++f) {
        for (size_t c = 0; c < C; ++c)
          text += fmt::format("{}{:.6g}", c ? " " : "", clips[i][f * C + c]);
        text += "\n";
      }
      const std::string name = fmt::format("gen_{:03d}.bvh", i);
      if (!out_dir.empty()) {
        std::ofstream file(fs::path(out_dir) / name);
        file << text;
        if (!file) throw std::runtime_error("cannot write " + (fs::path(out_dir) / name).string());
      }
      if (!preview.empty() && i < 8) {
        const motion::Motion m = motion::parse_bvh(text, name, info.unit_metres);
        rows.push_back({name, motion::joint_positions(m), frames});
      }
    }
    if (!preview.empty())
      motion::write_filmstrip(preview, rows, info.joint_names, info.joint_parents, preview_every);
    std::cout << fmt::format("wrote {} sequence(s) of {} frames{}{}\n", count, frames,
                             out_dir.empty() ? "" : " to " + out_dir,
                             preview.empty() ? "" : ", preview " + preview);
  } catch (const motion::InvalidArgument& e) {
    std::cerr << "motion-generate: invalid argument: " << e.what() << "\n";
    return 2;
  } catch (const motion::NotFound& e) {
    std::cerr << "motion-generate: not found: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "motion-generate: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
