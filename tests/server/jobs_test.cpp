// Jobs over real gRPC with the real motion-train and motion-eval as the server's children: tiny
// training runs (tens of steps, batch 4, on the 7 walk trials of the asfamc release, one thread)
// watched to completion, registered, activated and streamed from; an evaluation's report; cancel
// with a checkpoint kept; kill -9 of a motion-server process mid-job, then a restart on the same
// state directory, INTERRUPTED and Resume; a crashing job; bad input; auth.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "motion/v1/jobs.grpc.pb.h"
#include "server/jobs/job_process.h"
#include "tests/run_tool.h"
#include "tests/spawn_process.h"
#include "tests/server/test_server.h"
#include "tests/temp_path.h"

namespace fs = std::filesystem;

namespace motion::test {
namespace {

const char* kTrain = MOTION_BINARY_DIR "/model/tools/motion-train";
const char* kEval = MOTION_BINARY_DIR "/model/tools/motion-eval";

// A directory of the test's own, removed at the end.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(temp_path(name + "-" + std::to_string(std::random_device{}()))) {
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

void jobs_on(server::ServerConfig& c, const fs::path& state) {
  c.state_dir = state.string();
  c.data_root = MOTION_DATA_DIR;
  c.configs_dir = MOTION_SOURCE_DIR "/models";
  c.motion_train = kTrain;
  c.motion_eval = kEval;
  c.job_threads = 1;
  c.job_cancel_grace_seconds = 20;
}

// `steps` steps of a tiny model; a progress line every 5 steps, a checkpoint every 50.
v1::StartTrainingRequest tiny(const std::string& version, int steps = 20) {
  v1::StartTrainingRequest r;
  r.set_dataset("cmu");
  r.set_release("asfamc");
  r.add_labels("walk");
  r.set_config_toml(
      "[model]\nlatent = 8\n[train]\nbatch = 4\nrollout = 2\nval_every = 0\nlog_every = 5\n"
      "checkpoint_every = 50\n");
  r.set_steps(steps);
  r.set_threads(1);
  r.set_version(version);
  return r;
}

grpc::Status start(const std::shared_ptr<grpc::Channel>& ch, const v1::StartTrainingRequest& r,
                   v1::Job* job, const std::string& token = "") {
  grpc::ClientContext ctx;
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  return v1::Jobs::NewStub(ch)->StartTraining(&ctx, r, job);
}

v1::Job get(const std::shared_ptr<grpc::Channel>& ch, const std::string& id, const std::string& token = "") {
  grpc::ClientContext ctx;
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  v1::GetJobRequest r;
  r.set_id(id);
  v1::Job job;
  EXPECT_TRUE(v1::Jobs::NewStub(ch)->Get(&ctx, r, &job).ok());
  return job;
}

struct Watched {
  std::vector<v1::Job> snapshots;
  grpc::Status status;
  const v1::Job& last() const { return snapshots.back(); }
};

// Watches until the server ends the stream; `on_job` may act on each snapshot.
Watched watch(const std::shared_ptr<grpc::Channel>& ch, const std::string& id,
              const std::function<void(const v1::Job&)>& on_job = {}) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  v1::WatchJobRequest r;
  r.set_id(id);
  auto reader = v1::Jobs::NewStub(ch)->Watch(&ctx, r);
  Watched w;
  for (v1::Job job; reader->Read(&job);) {
    if (on_job) on_job(job);
    w.snapshots.push_back(job);
  }
  w.status = reader->Finish();
  if (w.snapshots.empty()) w.snapshots.emplace_back();
  return w;
}

grpc::Status cancel(const std::shared_ptr<grpc::Channel>& ch, const std::string& id, const std::string& token = "") {
  grpc::ClientContext ctx;
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  v1::CancelJobRequest r;
  r.set_id(id);
  v1::Job job;
  return v1::Jobs::NewStub(ch)->Cancel(&ctx, r, &job);
}

grpc::Status resume(const std::shared_ptr<grpc::Channel>& ch, const std::string& id, const std::string& token = "") {
  grpc::ClientContext ctx;
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  v1::ResumeJobRequest r;
  r.set_id(id);
  v1::Job job;
  return v1::Jobs::NewStub(ch)->Resume(&ctx, r, &job);
}

void expect_error(const grpc::Status& s, grpc::StatusCode code, const std::string& field) {
  EXPECT_EQ(s.error_code(), code) << s.error_message();
  EXPECT_NE(s.error_message().find(field), std::string::npos) << s.error_message();
}

TEST(Jobs, TrainingWatchedToCompletionIsRegisteredActivatedAndStreamed) {
  TempDir state("jobs-state");
  TestServer t([&](server::ServerConfig& c) { jobs_on(c, state.path); });
  v1::Job job;
  ASSERT_TRUE(start(t.channel(), tiny("mine"), &job).ok());
  EXPECT_EQ(job.kind(), v1::JOB_KIND_TRAINING);
  // While it runs, the progress gauge is at least the fraction of steps the snapshot reports
  // (it is set before a snapshot goes out, and only grows) and at most 1; 0 once nothing runs.
  double progress_seen = 0;
  const Watched w = watch(t.channel(), job.id(), [&](const v1::Job& j) {
    if (j.state() != v1::JOB_STATE_RUNNING || j.progress().step() == 0) return;
    const double ratio = sample(http_get(t.metrics_port(), "/metrics"), "motion_job_progress_ratio{kind=\"training\"}");
    if (ratio == 0) return;  // it ended meanwhile
    EXPECT_GE(ratio, static_cast<double>(j.progress().step()) / j.progress().steps() - 1e-9);
    EXPECT_LE(ratio, 1);
    progress_seen = std::max(progress_seen, ratio);
  });
  ASSERT_TRUE(w.status.ok()) << w.status.error_message();
  ASSERT_EQ(w.last().state(), v1::JOB_STATE_SUCCEEDED) << w.last().error();
  bool saw_running_progress = false;
  for (const auto& s : w.snapshots)
    if (s.state() == v1::JOB_STATE_RUNNING && s.progress().step() > 0) {
      saw_running_progress = true;
      EXPECT_EQ(s.progress().steps(), 20);
      EXPECT_GT(s.progress().losses().at("loss_t"), 0);
      EXPECT_GT(s.progress().pairs_per_s(), 0);
    }
  EXPECT_TRUE(saw_running_progress);
  EXPECT_EQ(w.last().progress().step(), 20);
  EXPECT_EQ(w.last().result_version(), "mine");
  EXPECT_EQ(w.last().exit_code(), 0);
  EXPECT_EQ(w.last().attempts(), 1);
  EXPECT_TRUE(fs::exists(state.path / "jobs" / (job.id() + ".json")));

  // Registered, not active; then activated and streamed from.
  auto models = v1::Models::NewStub(t.channel());
  {
    grpc::ClientContext ctx;
    v1::ListModelsResponse list;
    ASSERT_TRUE(models->List(&ctx, {}, &list).ok());
    bool found = false;
    for (const auto& m : list.models()) found = found || m.version() == "mine";
    EXPECT_TRUE(found);
    EXPECT_EQ(list.active_version(), "v1");
  }
  {
    grpc::ClientContext ctx;
    v1::ActivateModelRequest r;
    r.set_version("mine");
    v1::ActivateModelResponse out;
    ASSERT_TRUE(models->Activate(&ctx, r, &out).ok());
  }
  v1::OpenSession open;
  open.set_max_frames(5);
  const StreamResult stream = run_stream(t.channel(), open);
  ASSERT_TRUE(stream.status.ok()) << stream.status.error_message();
  EXPECT_EQ(stream.header.model_version(), "mine");
  EXPECT_EQ(stream.frames.size(), 5u);

  // The name is taken now; a finished job does not resume.
  v1::Job again;
  expect_error(start(t.channel(), tiny("mine"), &again), grpc::StatusCode::ALREADY_EXISTS, "version");
  expect_error(resume(t.channel(), job.id()), grpc::StatusCode::FAILED_PRECONDITION, "id");
  expect_error(cancel(t.channel(), job.id()), grpc::StatusCode::FAILED_PRECONDITION, "id");

  const std::string metrics = http_get(t.metrics_port(), "/metrics");
  EXPECT_EQ(sample(metrics, "motion_job_ends_total{kind=\"training\",result=\"succeeded\"}"), 1);
  EXPECT_EQ(sample(metrics, "motion_jobs{kind=\"training\",state=\"succeeded\"}"), 1);
  EXPECT_EQ(sample(metrics, "motion_job_starts_total{kind=\"training\"}"), 1);
  EXPECT_GT(progress_seen, 0);
  EXPECT_EQ(sample(metrics, "motion_job_progress_ratio{kind=\"training\"}"), 0);
  // One run observed, for as long as the job's own record says it ran.
  EXPECT_EQ(sample(metrics, "motion_job_duration_seconds_count{kind=\"training\"}"), 1);
  EXPECT_NEAR(sample(metrics, "motion_job_duration_seconds_sum{kind=\"training\"}"),
              w.last().ended_unix() - w.last().started_unix(), 1e-6);
}

// `activate`: motion-eval gate of the registered version against the server's bars file; activated
// only when every bar passes.
TEST(Jobs, ActivationFollowsTheGate) {
  TempDir state("jobs-state");
  const fs::path bars = state.path / "bars.toml";
  auto write_bars = [&](const std::string& metric, const std::string& test) {
    std::ofstream(bars) << "[[bar]]\nname = \"b\"\nmetric = \"" << metric << "\"\ntest = \""
                        << test << "\"\nvalue = 1000000000\n";
  };
  TestServer t([&](server::ServerConfig& c) {
    jobs_on(c, state.path);
    c.bars_file = bars.string();
  });
  auto train = [&](const std::string& version) {
    v1::StartTrainingRequest r = tiny(version);
    r.set_activate(true);
    r.set_quick_gate(true);
    v1::Job job;
    EXPECT_TRUE(start(t.channel(), r, &job).ok());
    return watch(t.channel(), job.id()).last();
  };
  auto active = [&] {
    grpc::ClientContext ctx;
    v1::ListModelsResponse list;
    EXPECT_TRUE(v1::Models::NewStub(t.channel())->List(&ctx, {}, &list).ok());
    return list.active_version();
  };
  write_bars("straightness", "min_each");  // no motion is 1e9 times straighter than real
  const v1::Job failed = train("gated-fail");
  ASSERT_EQ(failed.state(), v1::JOB_STATE_SUCCEEDED) << failed.error();
  EXPECT_EQ(failed.result_version(), "gated-fail");
  EXPECT_FALSE(failed.activated());
  EXPECT_NE(failed.gate().find("FAIL"), std::string::npos) << failed.gate();
  EXPECT_EQ(active(), "v1");

  write_bars("non_finite", "max_each");  // fewer than 1e9 non-finite values: passes
  const v1::Job passed = train("gated-pass");
  ASSERT_EQ(passed.state(), v1::JOB_STATE_SUCCEEDED) << passed.error();
  EXPECT_TRUE(passed.activated()) << passed.gate();
  EXPECT_EQ(active(), "gated-pass");
}

TEST(Jobs, EvaluationReportIsRetrievable) {
  TempDir state("jobs-state");
  TestServer t([&](server::ServerConfig& c) { jobs_on(c, state.path); });
  v1::StartEvaluationRequest r;
  r.set_version("v1");
  r.set_dataset("cmu");
  r.set_quick(true);
  r.set_rollouts(1);
  r.set_seconds(2);
  r.set_threads(1);
  v1::Job job;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(v1::Jobs::NewStub(t.channel())->StartEvaluation(&ctx, r, &job).ok());
  }
  const Watched w = watch(t.channel(), job.id());
  ASSERT_EQ(w.last().state(), v1::JOB_STATE_SUCCEEDED) << w.last().error();
  const v1::Job done = get(t.channel(), job.id());
  const auto report = nlohmann::json::parse(done.report_json());
  EXPECT_TRUE(report.contains("per_label")) << done.report_json().substr(0, 300);
  EXPECT_FALSE(done.report_markdown().empty());
  EXPECT_TRUE(fs::exists(fs::path(done.report_dir()) / "metrics.png"));
  {  // Models.Get names the version's latest evaluation
    grpc::ClientContext ctx;
    v1::GetModelRequest get_model;
    get_model.set_version("v1");
    v1::ModelDetail detail;
    ASSERT_TRUE(v1::Models::NewStub(t.channel())->Get(&ctx, get_model, &detail).ok());
    EXPECT_EQ(detail.latest_evaluation().job_id(), job.id());
    EXPECT_EQ(detail.latest_evaluation().report_markdown(), done.report_markdown());
  }

  grpc::ClientContext ctx;
  v1::ListJobsRequest filter;
  filter.set_kind(v1::JOB_KIND_EVALUATION);
  v1::ListJobsResponse list;
  ASSERT_TRUE(v1::Jobs::NewStub(t.channel())->List(&ctx, filter, &list).ok());
  ASSERT_EQ(list.jobs_size(), 1);
  EXPECT_EQ(list.jobs(0).id(), job.id());
  EXPECT_TRUE(list.jobs(0).report_json().empty());  // List leaves reports out
}

TEST(Jobs, CancelMidRunKeepsACheckpoint) {
  TempDir state("jobs-state");
  TestServer t([&](server::ServerConfig& c) { jobs_on(c, state.path); });
  v1::Job job;
  ASSERT_TRUE(start(t.channel(), tiny("long", 100000), &job).ok());
  bool cancelled = false;
  const Watched w = watch(t.channel(), job.id(), [&](const v1::Job& j) {
    if (!cancelled && j.progress().step() >= 10) {
      // The child runs niced, with its own thread budget.
      const auto record = nlohmann::json::parse(std::ifstream(state.path / "jobs" / (j.id() + ".json")));
      const std::string proc = "/proc/" + std::to_string(record.at("pid").get<int>());
      std::string stat;
      std::getline(std::ifstream(proc + "/stat"), stat);
      std::istringstream fields(stat.substr(stat.rfind(')') + 2));
      std::string field;
      for (int i = 3; i <= 19 && fields >> field; ++i) {
      }
      EXPECT_EQ(field, "10");  // field 19: nice
      std::ifstream env_file(proc + "/environ");
      const std::string env((std::istreambuf_iterator<char>(env_file)), std::istreambuf_iterator<char>());
      EXPECT_NE(env.find(std::string("OMP_NUM_THREADS=1") + '\0'), std::string::npos);
      cancelled = true;
      EXPECT_TRUE(cancel(t.channel(), j.id()).ok());
    }
  });
  ASSERT_TRUE(cancelled);
  ASSERT_EQ(w.last().state(), v1::JOB_STATE_CANCELLED) << w.last().error();
  EXPECT_GE(w.last().progress().checkpoint_step(), 10);  // SIGTERM: motion-train checkpointed
  EXPECT_TRUE(fs::exists(state.path / "work" / job.id() / "run" / "manifest.json"));
  EXPECT_FALSE(fs::exists(t.root() / "long"));  // not registered
}

TEST(Jobs, MotionctlVerbs) {
  TempDir state("jobs-state");
  TestServer t([&](server::ServerConfig& c) { jobs_on(c, state.path); });
  const std::string ctl = MOTION_BINARY_DIR "/client/motionctl --server " + t.address();
  const std::string config = (state.path / "over.toml").string();
  std::ofstream(config) << "[model]\nlatent = 8\n[train]\nbatch = 4\nrollout = 2\nval_every = 0\nlog_every = 5\n";
  const std::string train = ctl + " train --dataset cmu --release asfamc --labels walk --steps 20 --threads 1 --config " + config;
  std::string out;
  ASSERT_EQ(run_tool(train, "--version ctl --watch", out), 0) << out;
  EXPECT_NE(out.find("20/20"), std::string::npos) << out;
  EXPECT_NE(out.find("registered version ctl"), std::string::npos) << out;
  const std::string id = out.substr(0, out.find('\n'));
  EXPECT_EQ(run_tool(train, "--version ctl", out), 2) << out;  // ALREADY_EXISTS: a bad request
  EXPECT_NE(out.find("ALREADY_EXISTS"), std::string::npos) << out;
  ASSERT_EQ(run_tool(ctl, "jobs list --kind training", out), 0) << out;
  EXPECT_NE(out.find(id + " "), std::string::npos) << out;
  ASSERT_EQ(run_tool(ctl, "jobs get " + id, out), 0) << out;
  EXPECT_NE(out.find("succeeded"), std::string::npos) << out;
  EXPECT_EQ(run_tool(ctl, "jobs resume " + id, out), 2) << out;  // FAILED_PRECONDITION
  EXPECT_EQ(run_tool(ctl, "jobs get job-nope", out), 2) << out;  // NOT_FOUND
}

TEST(Jobs, QueueRunsAtMostKAndRefusesWhenFull) {
  TempDir state("jobs-state");
  TestServer t([&](server::ServerConfig& c) {
    jobs_on(c, state.path);
    c.max_running_jobs = 1;
    c.max_queued_jobs = 1;
  });
  v1::Job a, b, c;
  ASSERT_TRUE(start(t.channel(), tiny("a", 100000), &a).ok());
  ASSERT_TRUE(start(t.channel(), tiny("b", 100000), &b).ok());
  EXPECT_EQ(a.state(), v1::JOB_STATE_RUNNING);
  EXPECT_EQ(b.state(), v1::JOB_STATE_QUEUED);
  expect_error(start(t.channel(), tiny("c"), &c), grpc::StatusCode::RESOURCE_EXHAUSTED, "queue");
  expect_error(start(t.channel(), tiny("b"), &c), grpc::StatusCode::ALREADY_EXISTS, "version");
  ASSERT_TRUE(cancel(t.channel(), b.id()).ok());
  EXPECT_EQ(get(t.channel(), b.id()).state(), v1::JOB_STATE_CANCELLED);  // at once: never ran
  ASSERT_TRUE(cancel(t.channel(), a.id()).ok());
  EXPECT_EQ(watch(t.channel(), a.id()).last().state(), v1::JOB_STATE_CANCELLED);
}

TEST(Jobs, CrashingJobFailsWithItsStderr) {
  TempDir state("jobs-state"), data("jobs-data");
  fs::create_directories(data.path / "bad" / "mb");
  std::ofstream(data.path / "bad" / "index.tsv")
      << "trial\trelease\tfile\tskeleton\tframes\tlabel\tdescription\n"
      << "01_01\tmb\tmb/01_01.bvh\t\t100\twalk\twalk\n";
  std::ofstream(data.path / "bad" / "mb" / "01_01.bvh") << "HIERARCHY\nROOT broken {\n";
  TestServer t([&](server::ServerConfig& c) {
    jobs_on(c, state.path);
    c.data_root = data.path.string();
  });
  v1::StartTrainingRequest r = tiny("broken");
  r.set_dataset("bad");
  r.set_release("mb");
  v1::Job job;
  ASSERT_TRUE(start(t.channel(), r, &job).ok());
  const v1::Job end = watch(t.channel(), job.id()).last();
  ASSERT_EQ(end.state(), v1::JOB_STATE_FAILED);
  EXPECT_NE(end.exit_code(), 0);
  EXPECT_NE(end.error().find("motion-train"), std::string::npos) << end.error();
  EXPECT_FALSE(fs::exists(t.root() / "broken"));
}

TEST(Jobs, BadInputNamesTheField) {
  TempDir state("jobs-state"), data("jobs-data"), outside("jobs-outside");
  // Nothing here runs: a header-only index is enough for the checks before a job is queued.
  const std::string header = "trial\trelease\tfile\tskeleton\tframes\tlabel\tdescription\n";
  std::ofstream(outside.path / "index.tsv") << header;
  fs::create_directory_symlink(outside.path, data.path / "escape");
  fs::create_directories(data.path / "ok");
  std::ofstream(data.path / "ok" / "index.tsv") << header;
  TestServer t([&](server::ServerConfig& c) {
    jobs_on(c, state.path);
    c.data_root = data.path.string();
  });
  auto ch = t.channel();
  v1::Job job;
  auto with = [](const std::function<void(v1::StartTrainingRequest&)>& edit) {
    v1::StartTrainingRequest r = tiny("fresh");
    r.set_dataset("ok");
    edit(r);
    return r;
  };
  using grpc::StatusCode;
  expect_error(start(ch, with([](auto& r) { r.set_dataset("../cmu"); }), &job), StatusCode::INVALID_ARGUMENT, "dataset");
  expect_error(start(ch, with([](auto& r) { r.set_dataset("/etc"); }), &job), StatusCode::INVALID_ARGUMENT, "dataset");
  expect_error(start(ch, with([](auto& r) { r.set_dataset("escape"); }), &job), StatusCode::INVALID_ARGUMENT, "dataset");
  expect_error(start(ch, with([](auto& r) { r.set_dataset("nope"); }), &job), StatusCode::NOT_FOUND, "dataset");
  expect_error(start(ch, with([](auto& r) { r.set_dataset(""); }), &job), StatusCode::INVALID_ARGUMENT, "dataset");
  for (const std::string& bad : std::vector<std::string>{"", "a/b", "..", ".hidden", "sp ace", std::string(65, 'x')})
    expect_error(start(ch, with([&](auto& r) { r.set_version(bad); }), &job), StatusCode::INVALID_ARGUMENT, "version");
  expect_error(start(ch, with([](auto& r) { r.set_version("v1"); }), &job), StatusCode::ALREADY_EXISTS, "version");
  expect_error(start(ch, with([](auto& r) { r.set_config_toml("[train]\nbogus = 1\n"); }), &job),
               StatusCode::INVALID_ARGUMENT, "unknown key 'train.bogus'");
  expect_error(start(ch, with([](auto& r) { r.set_config_toml("[data]\ndata_root = \"/\"\n"); }), &job),
               StatusCode::INVALID_ARGUMENT, "config_toml");
  expect_error(start(ch, with([](auto& r) { r.set_config_toml("[train\n"); }), &job),
               StatusCode::INVALID_ARGUMENT, "config_toml");
  expect_error(start(ch, with([](auto& r) { r.set_config_toml("#" + std::string(70000, 'x') + "\n"); }), &job),
               StatusCode::INVALID_ARGUMENT, "config_toml");
  expect_error(start(ch, with([](auto& r) { r.set_base_config("nope"); }), &job), StatusCode::NOT_FOUND, "base_config");
  expect_error(start(ch, with([](auto& r) { r.set_base_config("../x"); }), &job), StatusCode::INVALID_ARGUMENT, "base_config");
  expect_error(start(ch, with([](auto& r) { r.clear_config_toml(); r.clear_labels(); r.clear_release(); r.set_from_version("nope"); }), &job),
               StatusCode::NOT_FOUND, "from_version");
  expect_error(start(ch, with([](auto& r) { r.set_from_version("v1"); }), &job), StatusCode::INVALID_ARGUMENT, "from_version");
  expect_error(start(ch, with([](auto& r) { r.set_threads(99); }), &job), StatusCode::INVALID_ARGUMENT, "threads");

  v1::StartEvaluationRequest eval;
  eval.set_version("nope");
  {
    grpc::ClientContext ctx;
    expect_error(v1::Jobs::NewStub(ch)->StartEvaluation(&ctx, eval, &job), StatusCode::NOT_FOUND, "version");
  }
  eval.set_version("v1");
  eval.set_split("train");
  {
    grpc::ClientContext ctx;
    expect_error(v1::Jobs::NewStub(ch)->StartEvaluation(&ctx, eval, &job), StatusCode::INVALID_ARGUMENT, "split");
  }
  {
    grpc::ClientContext ctx;
    v1::GetJobRequest r;
    r.set_id("job-nope");
    expect_error(v1::Jobs::NewStub(ch)->Get(&ctx, r, &job), StatusCode::NOT_FOUND, "id");
  }
  expect_error(resume(ch, ""), StatusCode::INVALID_ARGUMENT, "id");
  Watched w = watch(ch, "job-nope");
  expect_error(w.status, StatusCode::NOT_FOUND, "id");

  // Nothing was queued, and no work directory was left behind.
  grpc::ClientContext ctx;
  v1::ListJobsResponse list;
  ASSERT_TRUE(v1::Jobs::NewStub(ch)->List(&ctx, {}, &list).ok());
  EXPECT_EQ(list.jobs_size(), 0);
  EXPECT_TRUE(fs::is_empty(state.path / "work"));
}

TEST(Jobs, AdminTokenIsRequiredWhenConfigured) {
  TempDir state("jobs-state");
  const fs::path token_file = state.path / "token";
  std::ofstream(token_file) << "s3cret-token\n";
  TestServer t([&](server::ServerConfig& c) {
    jobs_on(c, state.path);
    c.admin_token_file = token_file.string();
  });
  auto list = [&](const std::string& authorization) {
    grpc::ClientContext ctx;
    if (!authorization.empty()) ctx.AddMetadata("authorization", authorization);
    v1::ListJobsResponse out;
    return v1::Jobs::NewStub(t.channel())->List(&ctx, {}, &out);
  };
  EXPECT_EQ(list("").error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(list("s3cret-token").error_code(), grpc::StatusCode::UNAUTHENTICATED);  // no "Bearer "
  EXPECT_EQ(list("Bearer wrong").error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(list("Bearer s3cret-token-and-more").error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_TRUE(list("Bearer s3cret-token").ok());
  v1::Job job;
  EXPECT_EQ(start(t.channel(), tiny("x"), &job).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  expect_error(start(t.channel(), tiny("v1"), &job, "s3cret-token"), grpc::StatusCode::ALREADY_EXISTS, "version");
  Watched w = watch(t.channel(), "job-x");
  EXPECT_EQ(w.status.error_code(), grpc::StatusCode::UNAUTHENTICATED);

  // Cancel, Resume and StartEvaluation refuse a wrong token, and refusing changes nothing: a
  // running job runs on, a cancelled one stays cancelled, no evaluation is queued.
  const std::string token = "s3cret-token";
  ASSERT_TRUE(start(t.channel(), tiny("long", 100000), &job, token).ok());
  EXPECT_EQ(cancel(t.channel(), job.id(), "nope").error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(cancel(t.channel(), job.id()).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  v1::Job now;  // runs on: past step 10 and still running (a cancelled job ends within a step)
  ASSERT_TRUE(eventually([&] {
    now = get(t.channel(), job.id(), token);
    return now.progress().step() >= 10 || now.state() >= v1::JOB_STATE_SUCCEEDED;  // or ended
  }));
  EXPECT_EQ(now.state(), v1::JOB_STATE_RUNNING) << "a refused cancel ended the job";
  ASSERT_TRUE(cancel(t.channel(), job.id(), token).ok());
  ASSERT_TRUE(eventually([&] { return get(t.channel(), job.id(), token).state() == v1::JOB_STATE_CANCELLED; }));
  EXPECT_EQ(resume(t.channel(), job.id(), "nope").error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(get(t.channel(), job.id(), token).state(), v1::JOB_STATE_CANCELLED);
  for (const char* wrong : {"", "nope"}) {
    grpc::ClientContext ctx;
    if (*wrong) ctx.AddMetadata("authorization", std::string("Bearer ") + wrong);
    v1::StartEvaluationRequest eval;
    eval.set_version("v1");
    EXPECT_EQ(v1::Jobs::NewStub(t.channel())->StartEvaluation(&ctx, eval, &job).error_code(),
              *wrong ? grpc::StatusCode::PERMISSION_DENIED : grpc::StatusCode::UNAUTHENTICATED);
  }
  {
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", "Bearer " + token);
    v1::ListJobsResponse jobs;
    ASSERT_TRUE(v1::Jobs::NewStub(t.channel())->List(&ctx, {}, &jobs).ok());
    EXPECT_EQ(jobs.jobs_size(), 1);  // the training job only
  }

  auto activate = [&](const std::string& token) {
    grpc::ClientContext ctx;
    if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
    v1::ActivateModelRequest r;
    r.set_version("v2");
    v1::ActivateModelResponse out;
    return v1::Models::NewStub(t.channel())->Activate(&ctx, r, &out);
  };
  EXPECT_EQ(activate("").error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(activate("nope").error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_TRUE(activate("s3cret-token").ok());
  // Streaming needs no admin token.
  v1::OpenSession open;
  open.set_max_frames(2);
  EXPECT_TRUE(run_stream(t.channel(), open).status.ok());
}

// Streaming's own token: required by Stream and Generate when configured, and no admin token.
TEST(Jobs, StreamTokenIsSeparate) {
  TempDir state("jobs-state");
  const fs::path token_file = state.path / "stream-token";
  std::ofstream(token_file) << "stream-secret\n";
  TestServer t([&](server::ServerConfig& c) { c.stream_token_file = token_file.string(); });
  auto stream = [&](const std::string& token) {
    auto stub = v1::MotionSynthesis::NewStub(t.channel());
    grpc::ClientContext ctx;
    if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
    v1::OpenSession open;
    open.set_max_frames(2);
    auto s = stub->Stream(&ctx);
    s->Write(open_request(open));
    for (v1::StreamResponse msg; s->Read(&msg);)
      if (msg.has_end()) s->WritesDone();
    return s->Finish();
  };
  EXPECT_EQ(stream("").error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(stream("wrong").error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_TRUE(stream("stream-secret").ok());
  auto generate = [&](const std::string& token) {
    auto stub = v1::MotionSynthesis::NewStub(t.channel());
    grpc::ClientContext ctx;
    if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
    v1::GenerateRequest r;
    r.set_count(1);
    r.set_frames(2);
    auto reader = stub->Generate(&ctx, r);
    for (v1::GenerateResponse msg; reader->Read(&msg);) {
    }
    return reader->Finish();
  };
  EXPECT_EQ(generate("").error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(generate("stream-secret").ok());
  // Admin RPCs keep their own rule (no admin token: loopback clients).
  grpc::ClientContext ctx;
  v1::ActivateModelRequest r;
  r.set_version("v2");
  v1::ActivateModelResponse out;
  EXPECT_TRUE(v1::Models::NewStub(t.channel())->Activate(&ctx, r, &out).ok());
}

TEST(Jobs, OffWithoutAStateDir) {
  TestServer t;
  grpc::ClientContext ctx;
  v1::ListJobsResponse out;
  expect_error(v1::Jobs::NewStub(t.channel())->List(&ctx, {}, &out),
               grpc::StatusCode::FAILED_PRECONDITION, "state_dir");
}

// --- kill -9 of a real motion-server process mid-job ---


int logged_port(const std::string& log_path) {
  std::ifstream in(log_path);
  std::stringstream s;
  s << in.rdbuf();
  const std::string log = s.str();
  const size_t at = log.find("listening on");
  const size_t port = at == std::string::npos ? at : log.find("(port ", at);
  return port == std::string::npos ? 0 : std::atoi(log.c_str() + port + 6);
}

TEST(Jobs, KilledServerLeavesTheJobInterruptedAndResumeFinishesIt) {
  TempDir state("jobs-state"), models("jobs-models");
  fs::create_directory_symlink(default_model_dir(), models.path / "v1");
  const std::string log = (state.path / "server.log").string();
  const pid_t server = spawn({MOTION_BINARY_DIR "/server/motion-server", "--listen", "127.0.0.1:0",
                              "--metrics", "", "--models-root", models.path.string(),
                              "--default-model", "v1", "--inference-threads", "1",
                              "--state-dir", state.path.string(), "--data-root", MOTION_DATA_DIR,
                              "--motion-train", kTrain, "--job-threads", "1"},
                             log);
  ASSERT_GT(server, 0);
  ASSERT_TRUE(eventually([&] { return logged_port(log) > 0; }));
  auto ch = grpc::CreateChannel("127.0.0.1:" + std::to_string(logged_port(log)),
                                grpc::InsecureChannelCredentials());
  v1::Job job;
  ASSERT_TRUE(eventually([&] { return start(ch, tiny("resumed", 300), &job).ok(); }));
  ASSERT_TRUE(eventually([&] { return get(ch, job.id()).progress().step() >= 10; }));
  const auto record = nlohmann::json::parse(std::ifstream(state.path / "jobs" / (job.id() + ".json")));
  const pid_t child = record.at("pid");
  ASSERT_GT(child, 0);
  kill(server, SIGKILL);
  waitpid(server, nullptr, 0);

  // The child is not left training: it checkpoints on its SIGTERM (parent death) and exits, or the
  // restarted server ends it.
  TestServer t([&](server::ServerConfig& c) { jobs_on(c, state.path); });
  EXPECT_TRUE(eventually([&] { return server::process_start_time(child) == 0; }, 30));
  const v1::Job interrupted = get(t.channel(), job.id());
  ASSERT_EQ(interrupted.state(), v1::JOB_STATE_INTERRUPTED);
  EXPECT_GE(interrupted.progress().checkpoint_step(), 10);
  ASSERT_TRUE(resume(t.channel(), job.id()).ok());
  bool first_progress_after_checkpoint = true;
  const Watched w = watch(t.channel(), job.id(), [&](const v1::Job& j) {
    // The resumed run's progress starts from its checkpoint, not from step 0.
    if (j.state() == v1::JOB_STATE_RUNNING && j.attempts() == 2 && j.progress().step() > 0 &&
        j.progress().step() < interrupted.progress().checkpoint_step())
      first_progress_after_checkpoint = false;
  });
  ASSERT_EQ(w.last().state(), v1::JOB_STATE_SUCCEEDED) << w.last().error();
  EXPECT_TRUE(first_progress_after_checkpoint);
  EXPECT_EQ(w.last().progress().step(), 300);
  EXPECT_EQ(w.last().attempts(), 2);
  EXPECT_TRUE(fs::exists(t.root() / "resumed" / "manifest.json"));

  // At one thread the resumed run equals an uninterrupted one, weight for weight.
  v1::Job straight;
  ASSERT_TRUE(start(t.channel(), tiny("straight", 300), &straight).ok());
  ASSERT_EQ(watch(t.channel(), straight.id()).last().state(), v1::JOB_STATE_SUCCEEDED);
  auto bytes = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  const std::string weights = bytes(t.root() / "straight" / "weights.native");
  EXPECT_FALSE(weights.empty());
  EXPECT_TRUE(weights == bytes(t.root() / "resumed" / "weights.native"));
}

}  // namespace
}  // namespace motion::test
