#pragma once
// The motion.v1 service handlers (gRPC callback API): MotionSynthesis creates a reactor per
// call; Models answers from the registry.
#include <grpcpp/grpcpp.h>

#include "motion/v1/models.grpc.pb.h"
#include "motion/v1/motion.grpc.pb.h"
#include "server/transport/runtime.h"

namespace motion::server {

class MotionSynthesisService : public v1::MotionSynthesis::CallbackService {
 public:
  explicit MotionSynthesisService(Runtime& rt) : rt_(rt) {}
  grpc::ServerBidiReactor<v1::StreamRequest, v1::StreamResponse>* Stream(
      grpc::CallbackServerContext* ctx) override;
  grpc::ServerBidiReactor<v1::GroupRequest, v1::GroupResponse>* StreamGroup(
      grpc::CallbackServerContext* ctx) override;
  grpc::ServerWriteReactor<v1::GenerateResponse>* Generate(
      grpc::CallbackServerContext* ctx, const v1::GenerateRequest* request) override;

 private:
  Runtime& rt_;
};

class ModelsService : public v1::Models::CallbackService {
 public:
  explicit ModelsService(Runtime& rt) : rt_(rt) {}
  grpc::ServerUnaryReactor* List(grpc::CallbackServerContext* ctx,
                                 const v1::ListModelsRequest* request,
                                 v1::ListModelsResponse* response) override;
  grpc::ServerUnaryReactor* Get(grpc::CallbackServerContext* ctx,
                                const v1::GetModelRequest* request,
                                v1::ModelDetail* response) override;
  // Loading can take a while: it runs on its own thread, not on a gRPC callback thread.
  grpc::ServerUnaryReactor* Activate(grpc::CallbackServerContext* ctx,
                                     const v1::ActivateModelRequest* request,
                                     v1::ActivateModelResponse* response) override;

 private:
  Runtime& rt_;
};

}  // namespace motion::server
