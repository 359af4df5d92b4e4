#pragma once
// motionctl's job verbs (train, evaluate, jobs list|get|watch|cancel|resume) over motion.v1.Jobs.
// Exit codes as the other verbs (connection.h); a watched job that does not succeed exits 1.
#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "motion/v1/jobs.grpc.pb.h"

namespace motion::client {

struct JobsClient {
  std::shared_ptr<grpc::Channel> channel;
  std::string token;     // admin bearer token; empty = none sent
  double timeout = 10;   // seconds per unary call

  int train(const v1::StartTrainingRequest& request, bool watch) const;
  int evaluate(const v1::StartEvaluationRequest& request, bool watch) const;
  // `state` / `kind`: lower-case names ("running", "training"); empty = all.
  int list(const std::string& state, const std::string& kind) const;
  int get(const std::string& id) const;
  // A live progress bar (a terminal) or one line per change, until the job ends.
  int watch(const std::string& id) const;
  int cancel(const std::string& id) const;
  int resume(const std::string& id, bool watch) const;

 private:
  void prepare(grpc::ClientContext& ctx, bool deadline = true) const;
};

// Reads a token file (whitespace trimmed); throws std::runtime_error when it cannot.
std::string read_token_file(const std::string& path);

}  // namespace motion::client
