#pragma once
// Checks a job request against the server's roots and turns it into the child's command line.
// Every check throws InvalidArgument / NotFound / FailedPrecondition naming the request field.
#include <string>
#include <vector>

#include "motion/v1/jobs.pb.h"
#include "server/jobs/job_process.h"
#include "server/operations/config.h"

namespace motion::server {

constexpr size_t kMaxConfigText = 64 * 1024;

// [A-Za-z0-9._-]{1,64}, not starting with '.'.
void check_version_name(const std::string& field, const std::string& name);

// `relative` resolved inside `root`: not absolute, no "..", and its real path (symlinks
// followed) still inside root's. Returns that real path; NotFound when it does not exist.
std::string resolve_inside(const std::string& root, const std::string& relative,
                           const std::string& field);

// Checks the request and writes the run's config (base config, then config_toml, then release
// and labels) to `config_path`, read back with the trainer's own reader so unknown keys get its
// message. Whether the version is free is the caller's check (it knows the queued jobs).
void prepare_training(const ServerConfig& config, const v1::StartTrainingRequest& request,
                      const std::string& config_path);
void check_evaluation(const ServerConfig& config, const v1::StartEvaluationRequest& request);

// The children's command lines, every path absolute. `resume`: continue the checkpoint in
// WORK/run.
ChildSpec training_child(const ServerConfig& config, const v1::StartTrainingRequest& request,
                         const std::string& work_dir, bool resume);
// `motion-eval gate` of the version a training job registered, into WORK/gate.
ChildSpec gate_child(const ServerConfig& config, const v1::StartTrainingRequest& request,
                     const std::string& work_dir);
ChildSpec evaluation_child(const ServerConfig& config, const v1::StartEvaluationRequest& request,
                           const std::string& work_dir);

}  // namespace motion::server
