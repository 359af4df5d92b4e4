#include "client/jobs_client.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <fstream>
#include <iostream>
#include <sstream>

#include "client/connection.h"

namespace motion::client {
namespace {

std::string lower(std::string s, const std::string& prefix) {
  s = s.substr(prefix.size());
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}
std::string state_name(v1::JobState s) { return lower(v1::JobState_Name(s), "JOB_STATE_"); }
std::string kind_name(v1::JobKind k) { return lower(v1::JobKind_Name(k), "JOB_KIND_"); }

int fail(const std::string& what, const grpc::Status& status) {
  std::cerr << "motionctl: " << what << ": " << describe(status) << "\n";
  return exit_code(status);
}

bool terminal(v1::JobState s) {
  return s == v1::JOB_STATE_SUCCEEDED || s == v1::JOB_STATE_FAILED ||
         s == v1::JOB_STATE_CANCELLED || s == v1::JOB_STATE_INTERRUPTED;
}

std::string what_of(const v1::Job& j) {
  return j.kind() == v1::JOB_KIND_TRAINING ? "-> " + j.training().version()
                                           : "eval " + j.evaluation().version();
}

void print_row(const v1::Job& j) {
  const auto& p = j.progress();
  std::cout << fmt::format("{:<24} {:<10} {:<11} {:>15} {}\n", j.id(), kind_name(j.kind()),
                           state_name(j.state()),
                           p.steps() > 0 ? fmt::format("{}/{}", p.step(), p.steps()) : "",
                           what_of(j));
}

// "[#####.....] 120/300 L_t 0.1234 KL 3.21 adv 0.233 L_d 0.250 345 pairs/s ETA 01:02"
std::string bar(const v1::Job& j) {
  const auto& p = j.progress();
  const int width = 30;
  const int filled = p.steps() > 0 ? static_cast<int>(width * p.step() / p.steps()) : 0;
  auto loss = [&](const char* key) {
    auto it = p.losses().find(key);
    return it == p.losses().end() ? 0.0 : it->second;
  };
  const int eta = static_cast<int>(p.eta_s());
  std::string line = fmt::format("[{}{}] {}/{} ", std::string(filled, '#'),
                                 std::string(width - filled, '.'), p.step(), p.steps());
  if (j.kind() == v1::JOB_KIND_TRAINING)
    line += fmt::format("L_t {:.4f} KL {:.2f} adv {:.3f} L_d {:.3f} {:.0f} pairs/s ", loss("loss_t"),
                        loss("loss_kl"), loss("loss_adv"), loss("loss_d"), p.pairs_per_s());
  return line + fmt::format("ETA {:02d}:{:02d}", eta / 60, eta % 60);
}

void print_job(const v1::Job& j) {
  std::cout << fmt::format("id        {}\nkind      {}\nstate     {}\nattempts  {}\n", j.id(),
                           kind_name(j.kind()), state_name(j.state()), j.attempts());
  if (j.progress().steps() > 0) std::cout << "progress  " << bar(j) << "\n";
  if (j.progress().checkpoint_step() > 0)
    std::cout << "checkpoint step " << j.progress().checkpoint_step() << "\n";
  if (!j.result_version().empty())
    std::cout << "version   " << j.result_version() << (j.activated() ? " (activated)" : "") << "\n";
  if (!j.gate().empty()) std::cout << "gate      " << j.gate() << "\n";
  if (!j.report_dir().empty()) std::cout << "report    " << j.report_dir() << "\n";
  if (!j.error().empty()) std::cout << "error     " << j.error() << "\n";
  if (!j.report_markdown().empty()) std::cout << "\n" << j.report_markdown();
}

int outcome(const v1::Job& j) {
  if (j.state() == v1::JOB_STATE_SUCCEEDED) return 0;
  std::cerr << fmt::format("motionctl: job {} {}", j.id(), state_name(j.state()));
  if (!j.error().empty()) std::cerr << ":\n" << j.error();
  std::cerr << "\n";
  return 1;
}

}  // namespace

std::string read_token_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("--token-file: cannot read " + path);
  std::stringstream text;
  text << in.rdbuf();
  std::string token = text.str();
  token.erase(token.find_last_not_of(" \t\r\n") + 1);
  token.erase(0, token.find_first_not_of(" \t\r\n"));
  return token;
}

void JobsClient::prepare(grpc::ClientContext& ctx, bool deadline) const {
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  if (deadline)
    ctx.set_deadline(std::chrono::system_clock::now() +
                     std::chrono::milliseconds(static_cast<int64_t>(timeout * 1000)));
}

int JobsClient::train(const v1::StartTrainingRequest& request, bool follow) const {
  grpc::ClientContext ctx;
  prepare(ctx);
  v1::Job job;
  const auto status = v1::Jobs::NewStub(channel)->StartTraining(&ctx, request, &job);
  if (!status.ok()) return fail("train", status);
  std::cout << job.id() << "\n";
  return follow ? watch(job.id()) : 0;
}

int JobsClient::evaluate(const v1::StartEvaluationRequest& request, bool follow) const {
  grpc::ClientContext ctx;
  prepare(ctx);
  v1::Job job;
  const auto status = v1::Jobs::NewStub(channel)->StartEvaluation(&ctx, request, &job);
  if (!status.ok()) return fail("evaluate", status);
  std::cout << job.id() << "\n";
  if (!follow) return 0;
  const int code = watch(job.id());
  return code == 0 ? get(job.id()) : code;
}

int JobsClient::list(const std::string& state, const std::string& kind) const {
  v1::ListJobsRequest request;
  if (!state.empty()) {
    v1::JobState s;
    std::string name = "JOB_STATE_" + state;
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::toupper(c); });
    if (!v1::JobState_Parse(name, &s) || s == v1::JOB_STATE_UNSPECIFIED) {
      std::cerr << "motionctl: --state must be queued, running, succeeded, failed, cancelled or interrupted\n";
      return 2;
    }
    request.set_state(s);
  }
  if (!kind.empty()) {
    if (kind != "training" && kind != "evaluation") {
      std::cerr << "motionctl: --kind must be training or evaluation\n";
      return 2;
    }
    request.set_kind(kind == "training" ? v1::JOB_KIND_TRAINING : v1::JOB_KIND_EVALUATION);
  }
  grpc::ClientContext ctx;
  prepare(ctx);
  v1::ListJobsResponse response;
  const auto status = v1::Jobs::NewStub(channel)->List(&ctx, request, &response);
  if (!status.ok()) return fail("jobs list", status);
  std::cout << fmt::format("{:<24} {:<10} {:<11} {:>15} {}\n", "ID", "KIND", "STATE", "STEP", "WHAT");
  for (const auto& j : response.jobs()) print_row(j);
  return 0;
}

int JobsClient::get(const std::string& id) const {
  grpc::ClientContext ctx;
  prepare(ctx);
  v1::GetJobRequest request;
  request.set_id(id);
  v1::Job job;
  const auto status = v1::Jobs::NewStub(channel)->Get(&ctx, request, &job);
  if (!status.ok()) return fail("jobs get", status);
  print_job(job);
  return 0;
}

int JobsClient::watch(const std::string& id) const {
  grpc::ClientContext ctx;
  prepare(ctx, /*deadline=*/false);  // as long as the job takes
  v1::WatchJobRequest request;
  request.set_id(id);
  auto reader = v1::Jobs::NewStub(channel)->Watch(&ctx, request);
  const bool tty = isatty(STDOUT_FILENO);
  v1::Job job;
  v1::JobState last_state = v1::JOB_STATE_UNSPECIFIED;
  int64_t last_step = -1;
  bool bar_open = false;
  auto last_line = std::chrono::steady_clock::now() - std::chrono::hours(1);
  for (v1::Job j; reader->Read(&j);) {
    job = j;
    if (j.state() != last_state) {
      if (bar_open) std::cout << "\n";
      bar_open = false;
      std::cout << fmt::format("{} {}\n", j.id(), state_name(j.state()));
      last_state = j.state();
    }
    if (j.state() == v1::JOB_STATE_RUNNING && j.progress().steps() > 0 &&
        j.progress().step() != last_step) {
      last_step = j.progress().step();
      const auto now = std::chrono::steady_clock::now();
      if (tty) {
        std::cout << "\r" << bar(j) << "  " << std::flush;
        bar_open = true;
      } else if (now - last_line >= std::chrono::seconds(2) || last_step == j.progress().steps()) {
        std::cout << bar(j) << "\n";  // a log, not a terminal: a line every 2 s at most
        last_line = now;
      }
    }
  }
  if (bar_open) std::cout << "\n";
  const auto status = reader->Finish();
  if (!status.ok()) return fail("jobs watch", status);
  if (!terminal(job.state())) return fail("jobs watch", {grpc::StatusCode::UNAVAILABLE, "the stream ended early"});
  if (!job.result_version().empty()) std::cout << "registered version " << job.result_version() << "\n";
  if (job.training().activate())
    std::cout << (job.activated() ? "activated after its gate:\n" : "") << job.gate() << "\n";
  return outcome(job);
}

int JobsClient::cancel(const std::string& id) const {
  grpc::ClientContext ctx;
  prepare(ctx);
  v1::CancelJobRequest request;
  request.set_id(id);
  v1::Job job;
  const auto status = v1::Jobs::NewStub(channel)->Cancel(&ctx, request, &job);
  if (!status.ok()) return fail("jobs cancel", status);
  std::cout << fmt::format("{} {}{}\n", job.id(), state_name(job.state()),
                           job.state() == v1::JOB_STATE_RUNNING ? " (stopping: SIGTERM sent)" : "");
  return 0;
}

int JobsClient::resume(const std::string& id, bool follow) const {
  grpc::ClientContext ctx;
  prepare(ctx);
  v1::ResumeJobRequest request;
  request.set_id(id);
  v1::Job job;
  const auto status = v1::Jobs::NewStub(channel)->Resume(&ctx, request, &job);
  if (!status.ok()) return fail("jobs resume", status);
  std::cout << fmt::format("{} {}\n", job.id(), state_name(job.state()));
  return follow ? watch(job.id()) : 0;
}

}  // namespace motion::client
