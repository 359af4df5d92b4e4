#include "server/jobs/job_request.h"

#include <filesystem>
#include <fstream>
#include <regex>
#include <toml++/toml.h>

#include "model/data/error.h"
#include "model/train/train_config.h"
#include "server/engine/errors.h"

namespace fs = std::filesystem;

namespace motion::server {
namespace {

// A tool named by a path is found from the child's working directory too.
std::string program(const std::string& tool) {
  return tool.find('/') == std::string::npos ? tool : fs::absolute(tool).string();
}

int job_threads(const ServerConfig& config, int requested, const char* field) {
  if (requested < 0 || requested > config.job_threads)
    throw InvalidArgument(std::string(field) + ": must be in [0, " +
                          std::to_string(config.job_threads) + "] (job_threads), got " +
                          std::to_string(requested));
  return requested == 0 ? 1 : requested;
}

// Overrides win key by key; tables merge.
void merge(toml::table& base, const toml::table& over) {
  for (const auto& [key, value] : over) {
    toml::node* mine = base.get(key);
    if (mine && mine->is_table() && value.is_table())
      merge(*mine->as_table(), *value.as_table());
    else
      base.insert_or_assign(key, value);
  }
}

toml::table parse_toml(const std::string& text, const std::string& field) {
  try {
    return toml::parse(text);
  } catch (const toml::parse_error& e) {
    throw InvalidArgument(field + ":" + std::to_string(e.source().begin.line) + ":" +
                          std::to_string(e.source().begin.column) + ": " +
                          std::string(e.description()));
  }
}

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (size_t at = 0; (at = text.find(from, at)) != std::string::npos; at += to.size())
    text.replace(at, from.size(), to);
  return text;
}

std::string version_dir(const ServerConfig& config, const std::string& field,
                        const std::string& version) {
  check_version_name(field, version);
  const fs::path dir = fs::absolute(fs::path(config.models_root) / version);
  if (!fs::exists(dir / "manifest.json"))
    throw NotFound(field + ": model version '" + version + "' not found");
  return dir.string();
}

}  // namespace

void check_version_name(const std::string& field, const std::string& name) {
  // No leading dot: hidden directories under the models root are installs in progress.
  static const std::regex ok("[A-Za-z0-9_-][A-Za-z0-9._-]{0,63}");
  if (!std::regex_match(name, ok))
    throw InvalidArgument(field + ": '" + name.substr(0, 80) +
                          "' is not a name ([A-Za-z0-9._-]{1,64}, not starting with '.')");
}

std::string resolve_inside(const std::string& root, const std::string& relative,
                           const std::string& field) {
  if (relative.empty()) throw InvalidArgument(field + ": required");
  const fs::path p(relative);
  if (p.is_absolute()) throw InvalidArgument(field + ": must be relative to the root, got '" + relative + "'");
  for (const auto& part : p)
    if (part == "..") throw InvalidArgument(field + ": may not contain '..', got '" + relative + "'");
  std::error_code ec;
  const fs::path real_root = fs::canonical(root, ec);
  if (ec) throw FailedPrecondition(field + ": the server's root " + root + " does not exist");
  const fs::path real = fs::canonical(real_root / p, ec);
  if (ec) throw NotFound(field + ": '" + relative + "' not found");
  const auto [end, _] = std::mismatch(real_root.begin(), real_root.end(), real.begin(), real.end());
  if (end != real_root.end())
    throw InvalidArgument(field + ": '" + relative + "' leads outside the root (symlink)");
  return real.string();
}

void prepare_training(const ServerConfig& config, const v1::StartTrainingRequest& r,
                      const std::string& config_path) {
  check_version_name("version", r.version());
  if (config.data_root.empty())
    throw FailedPrecondition("dataset: the server has no data_root");
  const std::string data = resolve_inside(config.data_root, r.dataset(), "dataset");
  if (!fs::exists(fs::path(data) / "index.tsv"))
    throw NotFound("dataset: '" + r.dataset() + "' has no index.tsv");
  if (r.steps() < 0) throw InvalidArgument("steps: must be >= 0, got " + std::to_string(r.steps()));
  job_threads(config, r.threads(), "threads");
  if (r.config_toml().size() > kMaxConfigText)
    throw InvalidArgument("config_toml: " + std::to_string(r.config_toml().size()) +
                          " bytes, at most " + std::to_string(kMaxConfigText));
  for (const auto& label : r.labels())
    if (label.empty()) throw InvalidArgument("labels: an empty label");
  if (r.activate() && !fs::exists(config.bars_file))
    throw FailedPrecondition("activate: the server's bars_file " + config.bars_file + " does not exist");
  if (!r.from_version().empty()) {
    version_dir(config, "from_version", r.from_version());
    if (!r.base_config().empty() || !r.config_toml().empty() || !r.release().empty() ||
        r.labels_size() > 0 || r.seed() != 0)
      throw InvalidArgument(
          "from_version: a fine-tune keeps the model's data, model and seed, so base_config, "
          "config_toml, release, labels and seed must be empty");
    return;
  }
  toml::table table;
  if (!r.base_config().empty()) {
    check_version_name("base_config", r.base_config());
    const fs::path base = fs::path(config.configs_dir) / (r.base_config() + ".toml");
    std::ifstream in(base);
    if (!in) throw NotFound("base_config: '" + r.base_config() + "' not found");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    table = parse_toml(text, "base_config");
  }
  const toml::table over = parse_toml(r.config_toml(), "config_toml");
  for (const char* key : {"data_root", "index_path"})
    if (over.at_path(std::string("data.") + key))
      throw InvalidArgument(std::string("config_toml: data.") + key +
                            " belongs to the service (name the dataset instead)");
  merge(table, over);
  if (!table.contains("data")) table.insert("data", toml::table{});
  toml::table& data_table = *table["data"].as_table();
  data_table.erase("data_root");  // a base config's own data place is not the request's
  data_table.erase("index_path");
  if (!r.release().empty()) data_table.insert_or_assign("release", r.release());
  if (r.labels_size() > 0) {
    toml::array labels;
    for (const auto& label : r.labels()) labels.push_back(label);
    data_table.insert_or_assign("labels", labels);
  }
  {
    std::ofstream out(config_path);
    out << table << "\n";
    if (!out.flush()) throw std::runtime_error("cannot write " + config_path);
  }
  try {
    read_train_config(config_path);
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(replace_all(e.what(), config_path, "config_toml"));
  }
}

void check_evaluation(const ServerConfig& config, const v1::StartEvaluationRequest& r) {
  version_dir(config, "version", r.version());
  if (!r.dataset().empty()) {
    if (config.data_root.empty()) throw FailedPrecondition("dataset: the server has no data_root");
    resolve_inside(config.data_root, r.dataset(), "dataset");
  }
  if (!r.split().empty() && r.split() != "validation" && r.split() != "test")
    throw InvalidArgument("split: must be validation or test, got '" + r.split() + "'");
  if (r.rollouts() < 0 || r.rollouts() > 1024)
    throw InvalidArgument("rollouts: must be in [0, 1024], got " + std::to_string(r.rollouts()));
  if (!(r.seconds() == 0 || (r.seconds() >= 2 && r.seconds() <= 3600)))
    throw InvalidArgument("seconds: must be 0 or in [2, 3600], got " + std::to_string(r.seconds()));
  job_threads(config, r.threads(), "threads");
}

ChildSpec training_child(const ServerConfig& config, const v1::StartTrainingRequest& r,
                         const std::string& work_dir, bool resume) {
  ChildSpec spec;
  spec.program = program(config.motion_train);
  spec.stderr_path = (fs::path(work_dir) / "stderr.log").string();
  spec.threads = job_threads(config, r.threads(), "threads");
  spec.nice = config.job_nice;
  auto& a = spec.args;
  const std::string run = (fs::absolute(work_dir) / "run").string();
  a = {"--out", run, "--data", resolve_inside(config.data_root, r.dataset(), "dataset"),
       "--threads", std::to_string(spec.threads), "--progress", "json"};
  if (r.steps() > 0) a.insert(a.end(), {"--steps", std::to_string(r.steps())});
  if (resume) {
    a.insert(a.end(), {"--resume", run});
  } else if (!r.from_version().empty()) {
    a.insert(a.end(), {"--from", version_dir(config, "from_version", r.from_version())});
  } else {
    a.insert(a.end(), {"--config", (fs::absolute(work_dir) / "config.toml").string()});
    if (r.seed() != 0) a.insert(a.end(), {"--seed", std::to_string(r.seed())});
  }
  return spec;
}

// A motion-eval child: `subcommand` (gate or report) of `version`, writing to work_dir/subcommand.
static ChildSpec motion_eval_child(const ServerConfig& config, int requested_threads,
                                   const std::string& subcommand, const std::string& version,
                                   const std::string& work_dir) {
  ChildSpec spec;
  spec.program = program(config.motion_eval);
  spec.stderr_path = (fs::path(work_dir) / "stderr.log").string();
  spec.threads = job_threads(config, requested_threads, "threads");
  spec.nice = config.job_nice;
  spec.args = {"--threads", std::to_string(spec.threads), "--progress", "json", subcommand,
               "--model", version_dir(config, "version", version),
               "--out", (fs::absolute(work_dir) / subcommand).string()};
  return spec;
}

ChildSpec gate_child(const ServerConfig& config, const v1::StartTrainingRequest& r,
                     const std::string& work_dir) {
  ChildSpec spec = motion_eval_child(config, r.threads(), "gate", r.version(), work_dir);
  spec.args.insert(spec.args.end(), {"--bars", fs::absolute(config.bars_file).string()});
  if (r.quick_gate()) spec.args.push_back("--quick");
  return spec;
}

ChildSpec evaluation_child(const ServerConfig& config, const v1::StartEvaluationRequest& r,
                           const std::string& work_dir) {
  ChildSpec spec = motion_eval_child(config, r.threads(), "report", r.version(), work_dir);
  auto& a = spec.args;
  if (!r.dataset().empty())
    a.insert(a.end(), {"--data", resolve_inside(config.data_root, r.dataset(), "dataset")});
  if (!r.split().empty()) a.insert(a.end(), {"--split", r.split()});
  if (r.rollouts() > 0) a.insert(a.end(), {"--rollouts", std::to_string(r.rollouts())});
  if (r.seconds() > 0) a.insert(a.end(), {"--seconds", std::to_string(r.seconds())});
  if (r.seed() != 0) a.insert(a.end(), {"--seed", std::to_string(r.seed())});
  if (r.quick()) a.push_back("--quick");
  return spec;
}

}  // namespace motion::server
