// motion-eval: trains the motion feature network and measures models against real motion
// (FID, diversity, classifier-free checks), with the real floor beside them.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include <CLI/CLI.hpp>
#include <ATen/Parallel.h>

#include "model/data/error.h"
#include "model/data/toml_file.h"
#include "model/eval/bars.h"
#include "model/eval/control_report.h"
#include "model/eval/evaluation.h"
#include "model/eval/evaluator_builder.h"
#include "model/eval/motion_report.h"
#include "model/eval/progress_reporter.h"

namespace {

using namespace motion;
using namespace motion::eval;

// The data sits beside the checkout (README); MOTION_DATA overrides.
std::string default_data_root() {
  const char* env = std::getenv("MOTION_DATA");
  return env && *env ? env : "../shared/data/cmu";
}

std::string dir_name(const std::string& dir) {
  std::filesystem::path p = std::filesystem::path(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

StyleMode parse_style(const std::string& name) {
  if (name == "ones") return StyleMode::kOnes;
  if (name == "current") return StyleMode::kCurrent;
  throw InvalidArgument("--style must be ones, current or default, got '" + name + "'");
}

void write_text(const std::string& path, const std::string& text) {
  if (path.empty()) return;
  std::ofstream out(path);
  out << text;
  if (!out) throw InvalidArgument("cannot write " + path);
}

nlohmann::json evaluator_summary(const FeatureNetwork& net, const std::string& dir) {
  const nlohmann::json& m = net.manifest();
  return {{"dir", dir}, {"version", m.value("version", "")}, {"window", net.config().window},
          {"fps", net.config().fps}, {"test", m.value("test", nlohmann::json::object())}};
}

// The report: JSON (rows + protocol) and Markdown (the table and how it was measured).
void report(const std::vector<EvaluationResult>& rows, const nlohmann::json& context, const std::string& json_path,
            const std::string& md_path, ProgressReporter& reporter) {
  nlohmann::json j = context;
  j["rows"] = nlohmann::json::array();
  for (const auto& r : rows) j["rows"].push_back(to_json(r));
  write_text(json_path, j.dump(2) + "\n");
  const std::string md = markdown_table(rows);
  write_text(md_path, md);
  if (reporter.json())
    reporter({{"event", "result"}, {"report", j}});
  else
    std::printf("%s", md.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"motion-eval: feature network, FID, diversity and the real floor"};
  app.require_subcommand(1);
  std::string progress_mode = "auto";
  int threads = 1;
  std::string engine_flag = "native";
  app.add_option("--progress", progress_mode, "auto (bar on a terminal, else JSON lines) | bar | json");
  app.add_option("--threads", threads, "intra-op threads of torch")->check(CLI::Range(1, 256));
  app.add_option("--engine", engine_flag,
                 "what runs the model in evaluate, report and gate: native (the engine the server runs) | torch");

  EvaluatorBuildConfig build;
  build.data_root = default_data_root();
  build.out_dir = "models/evaluator";
  auto* train = app.add_subcommand("train-evaluator", "train the GRU feature network on labelled windows");
  train->add_option("--data", build.data_root, "folder holding index.tsv");
  train->add_option("--out", build.out_dir, "evaluator directory to write (weights.pt + manifest.json)");
  train->add_option("--version", build.version, "version string stored in the manifest");
  train->add_option("--release", build.release, "mb | daz | asfamc");
  train->add_option("--labels", build.labels, "labels to classify")->delimiter(',');
  train->add_option("--fps", build.fps, "frames per second of the windows")->check(CLI::PositiveNumber);
  train->add_option("--window", build.window, "window length in frames")->check(CLI::Range(2, 10000));
  train->add_option("--test-stride", build.test_stride, "frames between test windows")->check(CLI::Range(1, 10000));
  std::string split_like;
  auto* split_seed_opt = train->add_option("--split-seed", build.split.split_seed, "seed of the trial split (the models' split)");
  train->add_option("--split-like", split_like,
                    "training config (models/default.toml) whose [data] split knobs to hold out: fractions, "
                    "held-out and excluded subjects, seed")
      ->excludes(split_seed_opt);
  train->add_option("--steps", build.training.steps, "optimiser steps")->check(CLI::Range(1, 10000000));
  train->add_option("--batch", build.training.batch, "windows per step")->check(CLI::Range(1, 65536));
  train->add_option("--lr", build.training.learning_rate, "Adam learning rate")->check(CLI::PositiveNumber);
  train->add_option("--seed", build.training.seed, "seed of initialisation and sampling");
  train->add_option("--eval-every", build.training.eval_every, "steps between test reports")->check(CLI::Range(1, 10000000));

  // evaluate and real-floor share the protocol and the outputs.
  ProtocolConfig protocol;
  std::string evaluator_dir = "models/evaluator", data_root, json_path, md_path;
  auto add_protocol = [&](CLI::App* cmd) {
    cmd->add_option("--evaluator", evaluator_dir, "feature network directory (default models/evaluator-RELEASE when it exists, else models/evaluator)");
    cmd->add_option("--data", data_root, "folder holding index.tsv (default: the model's, or ../shared/data/cmu)");
    cmd->add_option("--replications", protocol.replications, "replications with fresh samples")->check(CLI::Range(1, 1000));
    cmd->add_option("--samples", protocol.samples, "sequences per replication")->check(CLI::Range(2, 100000));
    cmd->add_option("--pairs", protocol.diversity_pairs, "diversity pairs")->check(CLI::Range(1, 1000000));
    cmd->add_option("--stride", protocol.stride, "frames between real test windows")->check(CLI::Range(1, 10000));
    cmd->add_option("--seed", protocol.seed, "seed of sampling; a fixed seed reproduces the run");
    cmd->add_option("--contact-height", protocol.contact_height, "foot contact threshold above the floor, m")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--json", json_path, "write the report as JSON");
    cmd->add_option("--markdown", md_path, "write the Markdown table");
  };
  std::vector<std::string> model_dirs, names;
  std::vector<std::string> style_names = {"default"};
  float noise_scale = 1;
  bool no_floor = false;
  auto* evaluate = app.add_subcommand("evaluate", "FID, diversity and classifier-free checks of models");
  add_protocol(evaluate);
  evaluate->add_option("--model", model_dirs, "model directory (repeat for several rows)")->required();
  evaluate->add_option("--name", names, "row label of each --model (default: the directory name)");
  evaluate->add_option("--style", style_names, "inference style input: ones | current | default (the model's); once, or once per --model");
  evaluate->add_option("--noise", noise_scale, "latent noise scale")->check(CLI::Range(0.0, 10.0));
  evaluate->add_option("--rollouts", protocol.rollouts, "long-horizon rollouts (0: skip)")->check(CLI::Range(0, 10000));
  evaluate->add_option("--rollout-frames", protocol.rollout_frames, "frames per rollout")->check(CLI::Range(2, 10000000));
  evaluate->add_option("--batch", protocol.batch, "sessions per batched step")->check(CLI::Range(1, 100000));
  evaluate->add_flag("--no-floor", no_floor, "skip the real-floor rows");

  DatasetConfig floor_data;
  bool split_seed_set = false;
  auto* floor = app.add_subcommand("real-floor", "FID and diversity of real against real (train vs test, test vs test)");
  add_protocol(floor);
  floor->add_option("--release", floor_data.release, "mb | daz | asfamc");
  floor->add_option("--labels", floor_data.labels, "labels of the real windows")->delimiter(',');
  floor->add_option("--split-seed", floor_data.split_seed, "seed of the trial split (default: the evaluator's)")
      ->each([&](const std::string&) { split_seed_set = true; });

  // report and gate: evaluation v2 (long rollouts as a user's engine sees them, bars).
  struct V2Flags {
    std::string model, split, out, bars, report_json;
    std::optional<double> seconds;
    std::optional<int> rollouts;
    std::optional<float> noise;
    std::optional<uint64_t> seed;
    std::vector<std::string> labels;
    bool quick = false, no_raw = false, no_filters = false;
  } v2;
  auto add_v2 = [&](CLI::App* cmd) {
    cmd->add_option("--model", v2.model, "model directory")->required();
    cmd->add_option("--split", v2.split, "validation | test | train (in-sample, for tuning filters of a model without a validation split): where the seeds come from (default test, or the bars')");
    cmd->add_option("--seconds", v2.seconds, "length of each rollout (default 300)")->check(CLI::Range(2.0, 3600.0));
    cmd->add_option("--rollouts", v2.rollouts, "rollouts, spread evenly over the labels (default 16)")->check(CLI::Range(1, 1024));
    cmd->add_option("--noise", v2.noise, "latent noise scale (default 1)")->check(CLI::Range(0.0, 10.0));
    cmd->add_option("--seed", v2.seed, "seed of the sessions' noise");
    cmd->add_option("--labels", v2.labels, "of the model's labels, those rolled out (default: all, or the bars')")
        ->delimiter(',');
    cmd->add_option("--data", data_root, "folder holding index.tsv (default: the model's)");
    cmd->add_option("--evaluator", evaluator_dir,
                    "feature network directory (FID; default models/evaluator-RELEASE when it exists, else "
                    "models/evaluator); skipped for another skeleton");
    cmd->add_option("--out", v2.out, "directory for report.json, report.md, metrics.png and time.png");
    cmd->add_flag("--quick", v2.quick, "4 rollouts of 20 s (tests, smoke runs)");
    cmd->add_flag("--no-raw", v2.no_raw, "skip the rollouts without the joint-limit clamp");
    cmd->add_flag("--no-filters", v2.no_filters, "without the model's filters (smoothing, projection, heading): the raw network");
  };
  auto* report_cmd = app.add_subcommand("report", "evaluation v2: long rollouts beside the real floor (JSON, Markdown, plots)");
  add_v2(report_cmd);
  auto* gate_cmd = app.add_subcommand("gate", "check a model against a bars file; exit 1 when a bar fails");
  add_v2(gate_cmd);
  gate_cmd->add_option("--bars", v2.bars, "bars TOML (models/bars.toml)")->required();
  gate_cmd->add_option("--report", v2.report_json, "check this report.json instead of rolling out");

  ControlReportConfig control_config;
  std::string control_model, control_out;
  auto* control_cmd = app.add_subcommand("control", "how a steerable model follows turn and speed commands");
  control_cmd->add_option("--model", control_model, "model directory")->required();
  control_cmd->add_option("--label", control_config.label, "seed trials of this label")->capture_default_str();
  control_cmd->add_option("--sessions", control_config.sessions, "sessions per command")->capture_default_str();
  control_cmd->add_option("--settle", control_config.settle_s, "seconds unsteered before the command")->capture_default_str();
  control_cmd->add_option("--hold", control_config.hold_s, "seconds after the command")->capture_default_str();
  control_cmd->add_option("--turns", control_config.turns_deg, "heading changes, degrees")->delimiter(',');
  control_cmd->add_option("--speeds", control_config.speed_fractions, "speeds as fractions of the model's range")
      ->delimiter(',');
  control_cmd->add_option("--seed", control_config.seed, "rng seed of session 0")->capture_default_str();
  control_cmd->add_option("--out", control_out, "directory for control.json and control.md");

  CLI11_PARSE(app, argc, argv);
  // The evaluator of a release (models/evaluator is mb's, models/evaluator-daz daz's) unless one was named.
  const auto use_release_evaluator = [&](const CLI::App* cmd, const std::string& release) {
    const std::string dir = "models/evaluator-" + release;
    if (cmd->count("--evaluator") == 0 && std::filesystem::exists(dir)) evaluator_dir = dir;
  };
  try {
    at::set_num_threads(threads);
    const auto mode = ProgressReporter::parse_mode(progress_mode);
    const Engine engine = parse_engine(engine_flag);
    if (*train) {
      if (!split_like.empty()) {
        const nlohmann::json config = read_toml_file(split_like);
        DatasetConfig d;
        try {
          config.value("data", nlohmann::json::object()).get_to(d);
        } catch (const std::exception& e) {
          throw InvalidArgument(split_like + ": " + e.what());
        }
        if (d.release != build.release)
          throw InvalidArgument(split_like + ": its [data] release is '" + d.release + "', the evaluator's --release '" +
                                build.release + "'");
        build.split = d;
      }
      ProgressReporter reporter(mode, "train-evaluator");
      const nlohmann::json manifest = build_evaluator(build, std::ref(reporter));
      reporter({{"event", "done"}, {"out", build.out_dir}, {"test", manifest["test"]}});
    }
    if (*control_cmd) {
      const auto g = load_engine(engine, control_model, threads);
      const nlohmann::json r = control_report(*g, control_config);
      const std::string md = control_report_markdown(r);
      if (!control_out.empty()) {
        std::filesystem::create_directories(control_out);
        write_text(control_out + "/control.json", r.dump(1) + "\n");
        write_text(control_out + "/control.md", md);
      }
      std::printf("%s", md.c_str());
      return 0;
    }
    if (*report_cmd || *gate_cmd) {
      ProgressReporter reporter(mode, "report");
      std::optional<Bars> bars;
      ReportConfig rc = v2.quick ? ReportConfig::quick() : ReportConfig{};
      if (*gate_cmd) {
        bars = read_bars(v2.bars);
        if (!v2.quick) rc = bars->rollouts;
        else rc.split = bars->rollouts.split, rc.labels = bars->rollouts.labels;
      }
      if (!v2.split.empty()) rc.split = v2.split;
      if (v2.seconds) rc.seconds = *v2.seconds;
      if (v2.rollouts) rc.rollouts = *v2.rollouts;
      if (v2.noise) rc.noise = *v2.noise;
      if (v2.seed) rc.seed = *v2.seed;
      if (!v2.labels.empty()) rc.labels = v2.labels;
      rc.raw = !v2.no_raw;
      rc.filters = !v2.no_filters;
      rc.engine = engine;
      nlohmann::json report;
      if (!v2.report_json.empty()) {
        std::ifstream in(v2.report_json);
        if (!in) throw NotFound("cannot open " + v2.report_json);
        report = nlohmann::json::parse(in, nullptr, false);
        if (report.is_discarded() || !report.contains("per_label"))
          throw ParseError(v2.report_json + ": not a motion-eval report");
      } else {
        use_release_evaluator(*report_cmd ? report_cmd : gate_cmd, read_model_record(v2.model, data_root).data.release);
        const std::optional<FeatureNetwork> net =
            std::filesystem::exists(evaluator_dir) ? std::optional<FeatureNetwork>(FeatureNetwork::load(evaluator_dir))
                                                   : std::nullopt;
        report = build_report(v2.model, data_root, net ? &*net : nullptr, rc, std::ref(reporter));
      }
      const std::string md = report_markdown(report);
      if (!v2.out.empty()) {
        std::filesystem::create_directories(v2.out);
        write_text(v2.out + "/report.json", report.dump(1) + "\n");
        write_text(v2.out + "/report.md", md);
        write_report_plots(report, v2.out);
      }
      if (!bars) {
        if (reporter.json()) reporter({{"event", "result"}, {"report", report}});
        else std::printf("%s", md.c_str());
        return 0;
      }
      const std::vector<BarResult> results = check_bars(report, bars->bars);
      bool pass = true;
      nlohmann::json j = nlohmann::json::array();
      for (const BarResult& r : results) {
        pass = pass && r.pass;
        j.push_back({{"bar", r.bar}, {"label", r.label}, {"measured", r.measured}, {"real", r.real},
                     {"threshold", r.threshold}, {"pass", r.pass}, {"detail", r.detail}});
      }
      if (!v2.out.empty()) write_text(v2.out + "/gate.md", bars_markdown(results));
      if (reporter.json()) reporter({{"event", "gate"}, {"pass", pass}, {"bars", j}});
      else std::printf("%s", bars_markdown(results).c_str());
      return pass ? 0 : 1;
    }
    if (*evaluate || *floor) {
      ProgressReporter reporter(mode, "load");
      if (*evaluate) use_release_evaluator(evaluate, read_model_record(model_dirs.front(), data_root).data.release);
      else use_release_evaluator(floor, floor_data.release);
      const FeatureNetwork net = FeatureNetwork::load(evaluator_dir);
      nlohmann::json context = {{"protocol", to_json(protocol)}, {"evaluator", evaluator_summary(net, evaluator_dir)}};
      std::vector<EvaluationResult> rows;
      DatasetConfig data;
      std::vector<ModelRecord> records;
      if (*evaluate) {
        if (style_names.size() != 1 && style_names.size() != model_dirs.size())
          throw InvalidArgument("--style given " + std::to_string(style_names.size()) + " times for " +
                                std::to_string(model_dirs.size()) + " --model (give it once or once per model)");
        if (!names.empty() && names.size() != model_dirs.size())
          throw InvalidArgument("--name given " + std::to_string(names.size()) + " times for " +
                                std::to_string(model_dirs.size()) + " --model");
        for (const auto& dir : model_dirs) records.push_back(read_model_record(dir, data_root));
        data = records.front().data;
        for (size_t i = 1; i < records.size(); ++i) {
          const DatasetConfig& d = records[i].data;
          if (d.release != data.release || d.labels != data.labels || d.split_seed != data.split_seed ||
              d.fps != data.fps || d.test_fraction != data.test_fraction)
            throw InvalidArgument("models " + model_dirs.front() + " and " + model_dirs[i] +
                                  " use different data selections or splits; evaluate them separately");
        }
      } else {
        data = floor_data;
        data.fps = net.config().fps;
        data.data_root = data_root.empty() ? default_data_root() : data_root;
        if (!split_seed_set) data.split_seed = net.manifest().at("data").value("split_seed", uint64_t{1});
      }
      if (data.data_root.empty()) data.data_root = default_data_root();
      context["data"] = {{"data_root", data.data_root}, {"release", data.release}, {"labels", data.labels},
                         {"fps", data.fps}, {"split_seed", data.split_seed}, {"test_fraction", data.test_fraction}};
      const RealReference ref = build_reference(net, data, protocol);
      context["data"]["test_trials"] = ref.test_trials;
      context["data"]["test_windows"] = ref.test_windows.count();
      context["data"]["floor_height_m"] = ref.floor;
      context["data"]["real_mean_joint_speed_mps"] = ref.limits.real_mean_speed;
      context["data"]["real_max_extent_m"] = ref.limits.real_max_extent;
      for (size_t i = 0; i < records.size(); ++i) {
        reporter.set_phase("evaluate " + model_dirs[i]);
        const auto gen = load_engine(engine, model_dirs[i], threads);
        const std::string& style_name = style_names[style_names.size() == 1 ? 0 : i];
        const StyleMode style = style_name == "default" ? gen->info().default_style : parse_style(style_name);
        EvaluationResult r = evaluate_generator(*gen, style, noise_scale, net, ref, protocol, std::ref(reporter));
        r.name = names.empty() ? dir_name(model_dirs[i]) : names[i];
        r.details["model_dir"] = model_dirs[i];
        r.details["model"] = records[i].summary;
        reporter({{"event", "row"}, {"name", r.name}, {"fid", r.fid.mean}, {"diversity", r.diversity.mean}});
        rows.push_back(std::move(r));
      }
      if (*floor || !no_floor) {
        reporter.set_phase("real-floor");
        for (auto& r : real_floor(net, ref, protocol, std::ref(reporter))) rows.push_back(std::move(r));
      }
      report(rows, context, json_path, md_path, reporter);
    }
    return 0;
  } catch (const InvalidArgument& e) {
    std::fprintf(stderr, "motion-eval: invalid argument: %s\n", e.what());
    return 2;
  } catch (const NotFound& e) {
    std::fprintf(stderr, "motion-eval: not found: %s\n", e.what());
    return 3;
  } catch (const ParseError& e) {
    std::fprintf(stderr, "motion-eval: parse error: %s\n", e.what());
    return 4;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "motion-eval: %s\n", e.what());
    return 1;
  }
}
