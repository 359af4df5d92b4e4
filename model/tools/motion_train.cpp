// motion-train: trains the AdaIN VAE-GAN and writes a checkpoint directory (models/README.md).
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <optional>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "model/data/error.h"
#include "model/runtime/native_weights.h"
#include "model/train/trainer.h"

namespace {

// SIGTERM (motion-server's Cancel, a shutdown) ends the run after the current step with a
// checkpoint, so `--resume` continues it.
std::atomic<bool> stop_requested{false};
extern "C" void on_sigterm(int) { stop_requested = true; }

// A one-line bar with ETA and the current losses (TTY), or the events as JSON lines.
struct Progress {
  bool json = false;
  void operator()(const nlohmann::json& e) const {
    if (json) {
      std::cout << e.dump() << std::endl;
      return;
    }
    const std::string kind = e.at("event");
    if (kind == "progress") {
      const int step = e.at("step"), steps = e.at("steps");
      const int width = 30, filled = steps > 0 ? width * step / steps : width;
      const double eta = e.at("eta_s");
      fmt::print("\r[{}{}] {}/{} L_t {:.4f} KL {:.2f} adv {:.3f} L_d {:.3f} {:.0f} pairs/s ETA {:02d}:{:02d}  ",
                 std::string(filled, '#'), std::string(width - filled, '.'), step, steps,
                 e.value("loss_t", 0.0), e.value("loss_kl", 0.0), e.value("loss_adv", 0.0),
                 e.value("loss_d", 0.0), e.value("pairs_per_s", 0.0), int(eta) / 60, int(eta) % 60);
      std::fflush(stdout);
    } else if (kind == "validation") {
      fmt::print("\nstep {}: test L_t {:.4f} (z = mu: {:.4f}), copy-current-pose baseline {:.4f}\n",
                 e.at("step").get<int>(), e.value("val_t", 0.0), e.value("val_t_mean", 0.0),
                 e.value("copy_t", 0.0));
    }
  }
};

}  // namespace

// `motion-train export DIR`: the native engine's weights file for a checkpoint written before the
// trainer wrote one (docs/NATIVE_WEIGHTS.md).
int export_main(int argc, char** argv) {
  CLI::App app{"Write the native weights file of an existing checkpoint and record it in its manifest"};
  std::string dir, filters_config, data;
  app.add_option("DIR", dir, "checkpoint directory (manifest.json + weights.pt)")->required();
  app.add_option("--filters", filters_config,
                 "TOML config whose [filters] replace the model's (the projector's database is rebuilt)");
  app.add_option("--data", data, "folder holding index.tsv (default: the manifest's data root)");
  CLI11_PARSE(app, argc, argv);
  try {
    std::optional<motion::FilterConfig> filters;
    if (!filters_config.empty()) filters = motion::read_train_config(filters_config).filters;
    motion::export_model(dir, filters, data);
    fmt::print("wrote {}/{}\n", dir, motion::kNativeWeightsFile);
  } catch (const motion::NotFound& e) {
    std::cerr << "motion-train export: not found: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "motion-train export: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "export") return export_main(argc - 1, argv + 1);
  std::signal(SIGTERM, on_sigterm);
  CLI::App app{"Train the AdaIN VAE-GAN of docs/MODEL.md on motion capture"};
  std::string config_path, out_dir, resume_dir, from_dir, progress_mode = "auto";
  // The data, the model and the seed belong to a run's weights and normaliser: --resume and --from refuse them.
  CLI::Option_group* fixed = app.add_option_group("Data and model", "fixed for a run (refused with --resume and --from)");
  fixed->add_option("--config", config_path, "TOML config file ([data], [model], [train], [filters] tables)");
  app.add_option("--out", out_dir, "checkpoint directory to write")->required();
  auto* resume_option = app.add_option("--resume", resume_dir, "continue the run saved in this checkpoint directory ([train] flags may change)");
  app.add_option("--from", from_dir,
                 "fine-tune the weights in this checkpoint directory, which needs no trainer state (a shipped model): "
                 "as --resume, but with new optimisers and recovery pool")
      ->excludes(resume_option);
  // One flag per knob of the config (model/train/train_config.h); each overrides the config file.
  const auto& knobs = motion::all_train_config_knobs();
  std::vector<std::optional<std::string>> flag_values(knobs.size());
  for (size_t i = 0; i < knobs.size(); ++i) {
    CLI::App* group = knobs[i].scope == motion::KnobScope::kRun ? fixed : &app;
    group->add_option(knobs[i].flag, flag_values[i], knobs[i].help);
  }
  app.add_option("--progress", progress_mode, "auto | bar | json")
      ->check(CLI::IsMember({"auto", "bar", "json"}));
  CLI11_PARSE(app, argc, argv);

  auto apply_flags = [&](motion::TrainConfig& t) {
    for (size_t i = 0; i < knobs.size(); ++i) {
      if (!flag_values[i]) continue;
      try {
        knobs[i].set(t, knobs[i].from_text(*flag_values[i]));
      } catch (const std::exception& e) {
        throw motion::InvalidArgument(knobs[i].flag + ": " + e.what());
      }
    }
  };
  std::vector<std::string> fixed_flags;
  for (const CLI::Option* o : fixed->get_options())
    if (o->count() > 0) fixed_flags.push_back(o->get_name());

  try {
    std::unique_ptr<motion::Trainer> trainer;
    if (!resume_dir.empty() || !from_dir.empty()) {
      const char* flag = resume_dir.empty() ? "--from" : "--resume";
      if (!fixed_flags.empty())
        throw motion::InvalidArgument(fmt::format(
            "{} continues a run with its own data, model and seed, so {} may not be given: "
            "only [train] flags (steps, batch, rollout, learning rates, loss weights, noise, ...) may change",
            flag, fmt::join(fixed_flags, ", ")));
      trainer = resume_dir.empty() ? motion::Trainer::fine_tune(from_dir, apply_flags)
                                   : motion::Trainer::resume(resume_dir, apply_flags);
    } else {
      motion::TrainConfig c;
      if (!config_path.empty()) c = motion::read_train_config(config_path);
      apply_flags(c);
      if (c.data.data_root.empty()) {
        // The data's own folder: bandai/ for Bandai-Namco's release, cmu/ for CMU's.
        const char* env_data = std::getenv("MOTION_DATA_DIR");
        c.data.data_root = (env_data ? std::string(env_data) : std::string("../shared/data")) +
                           (c.data.release == "bandai" ? "/bandai" : "/cmu");
      }
      c.validate();
      trainer = std::make_unique<motion::Trainer>(c, motion::Dataset::load(c.data));
    }
    Progress progress;
    progress.json = progress_mode == "json" || (progress_mode == "auto" && !isatty(STDOUT_FILENO));
    if (!trainer->run(out_dir, progress, &stop_requested)) {
      if (progress.json)
        std::cout << nlohmann::json{{"event", "stopped"}, {"dir", out_dir}, {"step", trainer->step()}}.dump()
                  << std::endl;
      else
        fmt::print("\nSIGTERM: wrote checkpoint {} at step {}\n", out_dir, trainer->step());
      return 128 + SIGTERM;
    }
    if (progress.json)
      std::cout << nlohmann::json{{"event", "done"}, {"dir", out_dir}, {"step", trainer->step()}}.dump()
                << std::endl;
    else
      fmt::print("\nwrote checkpoint {}\n", out_dir);
  } catch (const motion::InvalidArgument& e) {
    std::cerr << "motion-train: invalid argument: " << e.what() << "\n";
    return 2;
  } catch (const motion::NotFound& e) {
    std::cerr << "motion-train: not found: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "motion-train: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
