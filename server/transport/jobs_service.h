#pragma once
// The motion.v1.Jobs handlers (gRPC callback API) over the JobManager; every call passes the
// admin check first.
#include <grpcpp/grpcpp.h>

#include "motion/v1/jobs.grpc.pb.h"
#include "server/jobs/job_manager.h"
#include "server/transport/token_auth.h"

namespace motion::server {

class JobsService : public v1::Jobs::CallbackService {
 public:
  // `jobs` null: jobs are off (no state_dir), every call FAILED_PRECONDITION.
  JobsService(JobManager* jobs, const TokenAuth& auth) : jobs_(jobs), auth_(auth) {}
  grpc::ServerUnaryReactor* StartTraining(grpc::CallbackServerContext* ctx,
                                          const v1::StartTrainingRequest* request,
                                          v1::Job* response) override;
  grpc::ServerUnaryReactor* StartEvaluation(grpc::CallbackServerContext* ctx,
                                            const v1::StartEvaluationRequest* request,
                                            v1::Job* response) override;
  grpc::ServerUnaryReactor* Get(grpc::CallbackServerContext* ctx, const v1::GetJobRequest* request,
                                v1::Job* response) override;
  grpc::ServerUnaryReactor* List(grpc::CallbackServerContext* ctx,
                                 const v1::ListJobsRequest* request,
                                 v1::ListJobsResponse* response) override;
  grpc::ServerWriteReactor<v1::Job>* Watch(grpc::CallbackServerContext* ctx,
                                           const v1::WatchJobRequest* request) override;
  grpc::ServerUnaryReactor* Cancel(grpc::CallbackServerContext* ctx,
                                   const v1::CancelJobRequest* request, v1::Job* response) override;
  grpc::ServerUnaryReactor* Resume(grpc::CallbackServerContext* ctx,
                                   const v1::ResumeJobRequest* request, v1::Job* response) override;

 private:
  template <typename Body>
  grpc::ServerUnaryReactor* unary(grpc::CallbackServerContext* ctx, Body&& body);

  JobManager* jobs_;
  const TokenAuth& auth_;
};

}  // namespace motion::server
