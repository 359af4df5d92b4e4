// Evaluation v2's report and gate: bars files, bar checks on known reports, and motion-eval
// report / gate end to end on the shipped model (quick: 4 rollouts of 20 s).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <set>

#include "model/data/error.h"
#include "model/eval/bars.h"
#include "model/runtime/native_weights.h"
#include "tests/run_tool.h"

namespace motion::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kTool = MOTION_BINARY_DIR "/model/tools/motion-eval";
const std::string kSource = MOTION_SOURCE_DIR;

class TempDir {
 public:
  TempDir() : path_(fs::temp_directory_path() / ("motion-report-" + std::to_string(::getpid()) + "-" +
                                                 ::testing::UnitTest::GetInstance()->current_test_info()->name())) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name, const std::string& text = "") const {
    const std::string p = (path_ / name).string();
    if (!text.empty()) std::ofstream(p) << text;
    return p;
  }

 private:
  fs::path path_;
};

std::string invalid_argument_message(const std::string& path) {
  try {
    read_bars(path);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(Bars, TheShippedBarsFileHoldsTheModelIssuesBars) {
  const Bars b = read_bars(kSource + "/models/bars.toml");
  EXPECT_EQ(b.rollouts.rollouts, 16);
  EXPECT_EQ(b.rollouts.seconds, 300);
  EXPECT_EQ(b.rollouts.split, "validation");
  EXPECT_EQ(b.bars.size(), 37u);
  int raw = 0, alone = 0, two_sided = 0;
  std::set<std::string> variety;
  for (const Bar& bar : b.bars) {
    raw += bar.raw, alone += bar.alone;
    two_sided += bar.test == BarTest::kRatioBetween || bar.test == BarTest::kWithinAbs;
    if (std::find(variety_metric_names().begin(), variety_metric_names().end(), bar.metric) != variety_metric_names().end())
      variety.insert(bar.metric);
  }
  EXPECT_EQ(raw, 2);     // the health bars run without the joint-limit clamp
  EXPECT_EQ(alone, 14);  // the network alone: health, path, posture, gait, smoothness, novelty, crowd, loop
  // Feet and smoothness bounded on both sides (hover, contact, airborne, jerk, acceleration; the
  // network alone's jerk and acceleration) and novelty.
  EXPECT_EQ(two_sided, 8);
  EXPECT_EQ(variety.size(), variety_metric_names().size());
}

TEST(Bars, BadFilesAreRefusedByName) {
  TempDir dir;
  EXPECT_THROW(read_bars(dir.file("missing.toml")), NotFound);
  EXPECT_THROW(read_bars(dir.file("syntax.toml", "[[bar]\n")), ParseError);
  const std::string bar = "[[bar]]\nname = \"b\"\nmetric = \"hover_m\"\ntest = \"max_ratio\"\nvalue = 1\n";
  EXPECT_NE(invalid_argument_message(dir.file("key.toml", bar + "colour = 1\n")).find("unknown key 'colour'"),
            std::string::npos);
  EXPECT_NE(invalid_argument_message(dir.file("test.toml", "[[bar]]\nname = \"b\"\nmetric = \"hover_m\"\ntest = \"most\"\n"))
                .find("bar 1 (b): unknown test 'most'"), std::string::npos);
  EXPECT_NE(invalid_argument_message(dir.file("metric.toml", "[[bar]]\nname = \"b\"\nmetric = \"hoover\"\ntest = \"max_ratio\"\n"))
                .find("unknown metric 'hoover'"), std::string::npos);
  EXPECT_NE(invalid_argument_message(dir.file("split.toml", "[rollouts]\nsplit = \"train\"\n" + bar)).find("split"),
            std::string::npos);
  EXPECT_NE(invalid_argument_message(dir.file("empty.toml", "[rollouts]\ncount = 4\n")).find("no [[bar]]"),
            std::string::npos);
  EXPECT_NE(invalid_argument_message(
                dir.file("between.toml", "[[bar]]\nname = \"b\"\nmetric = \"hover_m\"\ntest = \"ratio_between\"\nvalue = 0.5\n"))
                .find("bar 1 (b): ratio_between needs max > value"), std::string::npos);
  EXPECT_NE(invalid_argument_message(dir.file("both.toml", bar + "raw = true\nalone = true\n")).find("give one"),
            std::string::npos);
}

// A report of one label with two rollouts, in the shape build_report writes.
json known_report() {
  auto s = [](std::vector<double> v) {
    double sum = 0;
    for (double x : v) sum += x;
    std::vector<double> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    return json{{"mean", sum / v.size()}, {"median", sorted[sorted.size() / 2]}, {"values", v}};
  };
  json walk = {{"generated", {{"hover_m", s({0.03, 0.05})}, {"net_turn_dps", s({-1.0, 4.0})}, {"straightness", s({0.9, 0.95})}}},
               {"raw", {{"non_finite", s({0, 1})}}},
               {"alone", {{"hover_m", s({0.3, 0.5})}, {"lean_deg", s({1, 2})}}},
               {"alone_posture_windows", json::array({{{"name", "0-4 s"}, {"lean_deg", s({2, 4})}}})},
               // real hover: median 0.02 of three clips, one of them far off (mean 0.1)
               {"real", {{"hover_m", s({0.02, 0.015, 0.265})}, {"net_turn_dps", s({0.5})}, {"straightness", s({0.97})}}},
               {"real_range", {{"lean_deg", {0.0, 10.0}}}},
               {"posture_windows", json::array({{{"name", "0-4 s"}, {"lean_deg", s({2, 4})}},
                                                {{"name", "4-10 s"}, {"lean_deg", s({12, 14})}}})}};
  return {{"split", "validation"},
          {"per_label", {{"walk", walk}}},
          {"distribution", {{"floor_fid", 4.0}, {"points", json::array({{{"at_s", 300}, {"fid", 5.0}}})}}},
          {"one_step", {{"loss", 0.05}, {"copy_baseline", 0.058}, {"split", "validation"}}}};
}

// Runs `motion-eval --progress json report --quick ARGS --out OUT` and returns its report.json.
json quick_report(const std::string& args, const std::string& out) {
  std::string log;
  EXPECT_EQ(test::run_tool(kTool, "--progress json report --quick --data " MOTION_DATA_DIR "/cmu " + args + " --out " + out,
                           log), 0) << log;
  std::ifstream in(out + "/report.json");
  return json::parse(in, nullptr, false);
}

BarResult check_one(const Bar& bar) {
  const auto r = check_bars(known_report(), {bar});
  EXPECT_EQ(r.size(), 1u);
  return r.empty() ? BarResult{} : r[0];
}

TEST(Bars, ChecksAgainstTheRealFloorOfEachLabel) {
  // hover: generated mean 0.04 against the real median 0.02 -> ratio 2.
  EXPECT_NEAR(check_one({"h", "hover_m", BarTest::kMaxRatio, 2.5}).measured, 2.0, 1e-12);
  EXPECT_TRUE(check_one({"h", "hover_m", BarTest::kMaxRatio, 2.5}).pass);
  EXPECT_FALSE(check_one({"h", "hover_m", BarTest::kMaxRatio, 1.5}).pass);
  EXPECT_TRUE(check_one({"h", "hover_m", BarTest::kWithinRatio, 1.01}).pass);
  EXPECT_FALSE(check_one({"h", "hover_m", BarTest::kWithinRatio, 0.99}).pass);
  // Per rollout: the worst rollout decides and is reported.
  const BarResult turn = check_one({"t", "net_turn_dps", BarTest::kMaxAbsEach, 3});
  EXPECT_FALSE(turn.pass);
  EXPECT_EQ(turn.measured, 4.0);
  EXPECT_TRUE(check_one({"t", "net_turn_dps", BarTest::kMaxAbsEach, 4}).pass);
  const BarResult straight = check_one({"s", "straightness", BarTest::kMinEach, 0.8});
  EXPECT_TRUE(straight.pass);
  EXPECT_EQ(straight.measured, 0.9);
  EXPECT_FALSE(check_one({"s", "straightness", BarTest::kMinEach, 0.92}).pass);
  EXPECT_TRUE(check_one({"s", "straightness", BarTest::kMinMean, 0.92}).pass);
  // Two-sided: 2x real is outside [0.5, 1.5] and inside [0.5, 2.5]; 0.4x real is below both.
  EXPECT_FALSE(check_one({"h", "hover_m", BarTest::kRatioBetween, 0.5, false, false, 1.5}).pass);
  EXPECT_TRUE(check_one({"h", "hover_m", BarTest::kRatioBetween, 0.5, false, false, 2.5}).pass);
  EXPECT_FALSE(check_one({"h", "hover_m", BarTest::kRatioBetween, 2.5, false, false, 3.0}).pass);
  // Within an absolute distance: 0.04 - 0.02 = 0.02.
  const BarResult share = check_one({"a", "hover_m", BarTest::kWithinAbs, 0.025});
  EXPECT_TRUE(share.pass);
  EXPECT_NEAR(share.measured, 0.02, 1e-12);
  EXPECT_FALSE(check_one({"a", "hover_m", BarTest::kWithinAbs, 0.015}).pass);
  // The network alone has its own rollouts and posture windows: 0.4 / 0.02 = 20x real.
  EXPECT_NEAR(check_one({"h", "hover_m", BarTest::kMaxRatio, 2.5, false, true}).measured, 20.0, 1e-9);
  EXPECT_TRUE(check_one({"l", "lean_deg", BarTest::kInsideRealRange, 0, false, true}).pass);
  // Raw rollouts: one of them went non-finite.
  EXPECT_FALSE(check_one({"n", "non_finite", BarTest::kMaxEach, 0, true}).pass);
  // A metric the report does not hold fails, saying so.
  const BarResult missing = check_one({"m", "jerk_mps3", BarTest::kMaxRatio, 1.5});
  EXPECT_FALSE(missing.pass);
  EXPECT_NE(missing.detail.find("no generated jerk_mps3"), std::string::npos);
  // Posture: the 4-10 s window's mean lean (13) is outside the real 0-10.
  const BarResult lean = check_one({"l", "lean_deg", BarTest::kInsideRealRange, 0});
  EXPECT_FALSE(lean.pass);
  EXPECT_EQ(lean.measured, 13);
  EXPECT_NE(lean.detail.find("4-10 s"), std::string::npos);
  // Whole-model bars.
  const BarResult fid = check_one({"f", "", BarTest::kMaxFloorRatio, 1.5});
  EXPECT_TRUE(fid.pass);
  EXPECT_NEAR(fid.measured, 1.25, 1e-12);
  EXPECT_FALSE(check_one({"f", "", BarTest::kMaxFloorRatio, 1.2}).pass);
  EXPECT_TRUE(check_one({"c", "", BarTest::kBelowCopy, 0}).pass);
}

// End to end on the shipped model, from validation seeds (CI never reads the test split): report
// writes its files and numbers; gate passes loose bars and fails a bar the model cannot meet with
// exit 1.
TEST(ReportCli, QuickReportAndGateOnTheShippedModel) {
  TempDir dir;
  const std::string out = dir.file("report");
  const json r = quick_report("--split validation --model " + kSource + "/models/default --evaluator " + kSource +
                                    "/models/evaluator-daz", out);
  ASSERT_TRUE(r.is_object());
  std::string log;
  EXPECT_EQ(r["split"], "validation");
  EXPECT_EQ(r["rollouts"], 4);
  EXPECT_EQ(r["frames"], 600);
  EXPECT_EQ(r["engine"], "native");  // what the server runs
  for (const char* label : {"walk", "run"}) {
    const json& p = r["per_label"][label];
    // The network alone and the variety figures, each beside its real reference.
    EXPECT_EQ(p["alone"]["jerk_mps3"]["values"].size(), 2u) << label;
    EXPECT_EQ(p["alone_posture_windows"].size(), 4u) << label;
    EXPECT_EQ(p["generated"]["crowd_m"]["values"].size(), 28u) << label;  // pairs of 8 sessions
    EXPECT_EQ(p["alone"]["crowd_m"]["values"].size(), 28u) << label;
    for (const char* m : {"crowd_m", "self_repeat_m", "novelty_m"})
      EXPECT_GT(p["real"][m]["median"].get<double>(), 0.005) << label << " " << m;  // real takes differ
    EXPECT_TRUE(p["generated"]["noise_gap_m"]["mean"].is_number()) << label;
    EXPECT_TRUE(p["generated"]["filter_change_ratio"]["mean"].is_number()) << label;
    EXPECT_EQ(p["variety"]["crowd_by_noise_m"].size(), 4u) << label;  // noise 0, 0.5, 1, 1.5
    // At noise 0 the rng draws nothing: the crowd is clones whatever the model.
    EXPECT_LT(p["variety"]["crowd_by_noise_m"]["0"].get<double>(), 1e-4) << label;
    EXPECT_EQ(p["generated"]["hover_m"]["values"].size(), 2u) << label;
    EXPECT_EQ(p["raw"]["non_finite"]["values"].size(), 2u) << label;
    EXPECT_GE(p["real_clips"].get<int>(), 1) << label;
    EXPECT_TRUE(p["real"]["jerk_mps3"]["mean"].is_number()) << label;
    EXPECT_EQ(p["posture_windows"].size(), 4u) << label;  // 0-4, 4-10, 10-20 s, last 10%
    // Real motion stands on the ground it defines (a run's flight phases lift both feet).
    EXPECT_LT(p["real"]["hover_m"]["mean"].get<double>(), std::string(label) == "run" ? 0.1 : 0.05) << label;
  }
  ASSERT_TRUE(r["distribution"].contains("points")) << r["distribution"].dump();
  EXPECT_EQ(r["distribution"]["points"].back()["at_s"].get<double>(), 600 / 30.0 - 1 / 30.0);
  EXPECT_GT(r["distribution"]["floor_fid"].get<double>(), 0);
  for (const char* f : {"report.md", "metrics.png", "time.png", "crowd.png"}) EXPECT_TRUE(fs::exists(out + "/" + f)) << f;

  const std::string loose = dir.file("loose.toml",
      "[[bar]]\nname = \"loose hover\"\nmetric = \"hover_m\"\ntest = \"max_ratio\"\nvalue = 1000\n"
      "[[bar]]\nname = \"finite\"\nmetric = \"non_finite\"\ntest = \"max_each\"\nvalue = 0\nraw = true\n");
  EXPECT_EQ(test::run_tool(kTool, "--progress bar gate --model models/default --report " + out + "/report.json --bars " + loose, log), 0)
      << log;
  EXPECT_NE(log.find("4 of 4 bars pass"), std::string::npos) << log;  // two bars x two labels
  const std::string tight = dir.file("tight.toml",
      "[[bar]]\nname = \"impossible hover\"\nmetric = \"hover_m\"\ntest = \"max_ratio\"\nvalue = 0.0001\n");
  EXPECT_EQ(test::run_tool(kTool, "--progress bar gate --model models/default --report " + out + "/report.json --bars " + tight, log), 1)
      << log;
  EXPECT_NE(log.find("impossible hover | walk"), std::string::npos) << log;
  EXPECT_NE(log.find("**FAIL**"), std::string::npos) << log;

  // The shipped model's regression gate (CI notices a model that got clearly worse).
  EXPECT_EQ(test::run_tool(kTool, "--progress bar gate --model models/default --report " + out + "/report.json --bars " +
                                      kSource + "/tests/eval/quick_gate.toml", log), 0) << log;
  // Every bar of the file passes, each checked once per label of the report, or once for a bar
  // of the whole model (bars.h).
  size_t checks = 0;
  for (const Bar& bar : read_bars(kSource + "/tests/eval/quick_gate.toml").bars)
    checks += bar.test == BarTest::kMaxFloorRatio || bar.test == BarTest::kBelowCopy ? 1 : r["per_label"].size();
  const std::string all = std::to_string(checks);
  EXPECT_NE(log.find(all + " of " + all + " bars pass"), std::string::npos) << log;

  EXPECT_EQ(test::run_tool(kTool, "report --quick --split training --model " + kSource + "/models/default", log), 2) << log;
  EXPECT_NE(log.find("split must be validation, test or train"), std::string::npos) << log;
  EXPECT_EQ(test::run_tool(kTool, "--engine fast report --quick --model " + kSource + "/models/default", log), 2) << log;
  EXPECT_NE(log.find("--engine must be native or torch, got 'fast'"), std::string::npos) << log;
}

// The Bandai-Namco model's regression gate, with the crowd check: its sessions from one seed pose
// are not clones and its noise moves them; models/default, whose crowds are clones (issue 42),
// fails the variety bars of the same file and, being smoother than real, its jerk.
TEST(ReportCli, TheBandaiModelPassesItsGateWithTheCrowdCheckAndACloneCrowdFailsIt) {
  TempDir dir;
  const std::string bars = kSource + "/tests/eval/quick_gate_bandai.toml";
  std::string log;
  EXPECT_EQ(test::run_tool(kTool, "--progress bar gate --data " MOTION_DATA_DIR "/bandai --model " + kSource + "/models/bandai --out " +
                                      dir.file("bandai") + " --bars " + bars, log), 0) << log;
  size_t checks = 0;
  for (const Bar& bar : read_bars(bars).bars)
    checks += bar.test == BarTest::kMaxFloorRatio || bar.test == BarTest::kBelowCopy ? 1 : 2;  // walk, run
  const std::string all = std::to_string(checks);
  EXPECT_NE(log.find(all + " of " + all + " bars pass"), std::string::npos) << log;

  EXPECT_EQ(test::run_tool(kTool, "--progress bar gate --data " MOTION_DATA_DIR "/cmu --model " + kSource + "/models/default --out " +
                                      dir.file("default") + " --bars " + bars, log), 1) << log;
  // The gate's table row of `bar` for `label`.
  const auto row = [&log](const std::string& bar, const std::string& label) {
    const size_t at = log.find("| " + bar + " | " + label + " |");
    return at == std::string::npos ? std::string() : log.substr(at, log.find('\n', at) - at);
  };
  for (const char* bar : {"variety: crowd from one seed pose, >= 10 mm apart",
                          "variety: noise 0 and 1 from one seed and rng, >= 10 mm apart", "jerk"})
    for (const char* label : {"walk", "run"})
      EXPECT_NE(row(bar, label).find("**FAIL**"), std::string::npos) << bar << " " << label << "\n" << log;
}

// A copy of models/bandai with its manifest edited by `edit`, and `native` as its served weights
// if given (the other weights files are linked to the shipped ones, never written through).
std::string broken_copy(const TempDir& dir, const std::string& name, const std::function<void(json&)>& edit,
                        const std::string& native = "") {
  const fs::path from = kSource + "/models/bandai", to = dir.file(name);
  fs::create_directories(to);
  json m = json::parse(std::ifstream(from / "manifest.json"));
  edit(m);
  std::ofstream(to / "manifest.json") << m.dump();
  fs::create_symlink(from / "weights.pt", to / "weights.pt");
  if (native.empty())
    fs::create_symlink(from / kNativeWeightsFile, to / kNativeWeightsFile);
  else
    std::ofstream(to / kNativeWeightsFile, std::ios::binary) << native;
  return to.string();
}

// The gate gates: a network with every served weight perturbed (Gaussian, 0.3x each tensor's RMS:
// it wanders off its line and shuffles) and a model whose shins and feet are 15% longer than the legs it was
// trained on (its feet sink 11 cm) each fail the Bandai-Namco quick gate on the bars that see
// them, while the bars that cannot see them still pass. (The clone crowd is the test above.)
TEST(ReportCli, TheBandaiGateFailsAPerturbedNetworkAndSinkingFeet) {
  TempDir dir;
  const std::string bars = kSource + "/tests/eval/quick_gate_bandai.toml";
  const auto gate = [&](const std::string& model, std::string& log) {
    return test::run_tool(kTool, "--threads 1 gate --data " MOTION_DATA_DIR "/bandai --model " + model + " --out " +
                                     model + "-gate --bars " + bars, log);
  };
  // The row of `bar` for `label` in the gate's table of `model`.
  const auto result = [](const std::string& model, const std::string& bar, const std::string& label) {
    std::ifstream in(model + "-gate/gate.md");
    for (std::string line; std::getline(in, line);)
      if (line.rfind("| " + bar + " | " + label + " |", 0) == 0) return line;
    return std::string("missing");
  };
  std::string log;

  std::vector<NativeTensor> tensors = decode_native_weights(
      read_file_bytes(kSource + "/models/bandai/" + kNativeWeightsFile), "models/bandai");
  std::mt19937 rng(1);
  for (NativeTensor& t : tensors) {
    double sum = 0;
    for (float v : t.values) sum += double(v) * v;
    std::normal_distribution<float> noise(0.0f, 0.3f * float(std::sqrt(sum / t.values.size())));
    for (float& v : t.values) v += noise(rng);
  }
  const std::string bytes = encode_native_weights(tensors);
  const std::string perturbed = broken_copy(dir, "perturbed", [&](json& m) {
    m["native_weights"]["crc32"] = crc32_hex(crc32_of(bytes));
    m["native_weights"]["bytes"] = bytes.size();
  }, bytes);
  EXPECT_EQ(gate(perturbed, log), 1) << log;
  for (const char* bar : {"straightness", "left/right anti-phase"})
    for (const char* label : {"walk", "run"})
      EXPECT_NE(result(perturbed, bar, label).find("**FAIL**"), std::string::npos) << bar << " " << label << "\n" << log;

  const std::string sinking = broken_copy(dir, "sinking", [](json& m) {
    for (json& j : m["skeleton"]["joints"])
      if (j["name"].get<std::string>().rfind("LowerLeg_", 0) == 0 || j["name"].get<std::string>().rfind("Foot_", 0) == 0)
        for (json& x : j["offset"]) x = x.get<double>() * 1.15;
  });
  EXPECT_EQ(gate(sinking, log), 1) << log;
  for (const char* label : {"walk", "run"}) {
    EXPECT_NE(result(sinking, "hover", label).find("**FAIL**"), std::string::npos) << label << "\n" << log;
    EXPECT_NE(result(sinking, "straightness", label).find("| pass |"), std::string::npos) << label << "\n" << log;
  }
}

// A model of the daz skeleton (no toe joints: the feet end in End Sites) trained with a validation
// split, reported on that split with the daz feature network: the whole path a new model takes;
// one trained without a validation split is refused a validation report.
TEST(ReportCli, QuickValidationReportOfATinyDazModel) {
  TempDir dir;
  const std::string model = dir.file("daz-model");
  const auto train_tiny = [&](const std::string& validation_fraction, const std::string& out) {
    const std::string config = dir.file("tiny" + validation_fraction + ".toml",
        "[data]\nrelease = \"daz\"\nlabels = [\"walk\", \"run\"]\nvalidation_fraction = " + validation_fraction +
        "\n[model]\nlatent = 8\nencoder_channels = [8, 8, 8, 8, 8]\ndecoder_channels = [8, 8, 8, 8, 8, 8, 8]\n"
        "discriminator_hidden = [8]\n[train]\nbatch = 8\nsteps = 20\nthreads = 1\nval_every = 20\nlog_every = 10\n");
    std::string log;
    EXPECT_EQ(test::run_tool(MOTION_BINARY_DIR "/model/tools/motion-train", "--progress json --config " + config +
                                        " --data " MOTION_DATA_DIR "/cmu --out " + out, log), 0) << log;
  };
  train_tiny("0.2", model);
  const json r = quick_report("--split validation --model " + model + " --evaluator " + kSource + "/models/evaluator-daz",
                              dir.file("report"));
  ASSERT_TRUE(r.is_object());
  EXPECT_EQ(r["split"], "validation");
  EXPECT_EQ(r["chosen_on"], "validation");
  EXPECT_EQ(r["one_step"]["split"], "validation");
  EXPECT_FALSE(r["data"]["validation_trials"].empty());
  for (const auto& s : r["per_label"]["walk"]["seeds"])
    EXPECT_TRUE(std::count(r["data"]["validation_trials"].begin(), r["data"]["validation_trials"].end(), s["trial"]))
        << s["trial"] << " is not a validation trial";
  EXPECT_TRUE(r["per_label"]["walk"]["real"]["hover_m"]["median"].is_number());
  ASSERT_TRUE(r["distribution"].contains("points")) << r["distribution"].dump();
  EXPECT_EQ(r["distribution"]["evaluator"], "evaluator-daz-v2");

  const std::string no_validation = dir.file("no-validation");
  train_tiny("0.0", no_validation);
  std::string log;
  EXPECT_EQ(test::run_tool(kTool, "report --quick --split validation --model " + no_validation + " --data " +
                                      MOTION_DATA_DIR "/cmu", log), 2) << log;
  EXPECT_NE(log.find("trained without a validation split"), std::string::npos) << log;
}

// train-evaluator --split-like takes a training config's split: a config of another release, a
// misspelt key or a missing file is refused by name before any data is read.
TEST(EvaluatorCli, SplitLikeRefusesABadConfigByName) {
  TempDir dir;
  const std::string args = "train-evaluator --release daz --labels walk,run --steps 1 --out " + dir.file("ev") +
                           " --data " MOTION_DATA_DIR "/cmu --split-like ";
  std::string log;
  const std::string mb = dir.file("mb.toml", "[data]\nrelease = \"mb\"\n");
  EXPECT_EQ(test::run_tool(kTool, args + mb, log), 2) << log;
  EXPECT_NE(log.find("its [data] release is 'mb', the evaluator's --release 'daz'"), std::string::npos) << log;
  EXPECT_EQ(test::run_tool(kTool, args + dir.file("typo.toml", "[data]\nrelese = \"daz\"\n"), log), 2) << log;
  EXPECT_NE(log.find("unknown key 'data.relese'"), std::string::npos) << log;
  EXPECT_EQ(test::run_tool(kTool, args + dir.file("missing.toml"), log), 3) << log;
  EXPECT_FALSE(fs::exists(dir.file("ev")));
}

}  // namespace
}  // namespace motion::eval
