#include "server/transport/services.h"

#include <thread>

#include "model/data/error.h"
#include "server/jobs/job_manager.h"
#include "server/transport/convert.h"
#include "server/transport/generate_call.h"
#include "server/transport/group_call.h"
#include "server/transport/status.h"
#include "server/transport/stream_call.h"

namespace motion::server {
namespace {

void fill_summary(const VersionStatus& s, v1::ModelSummary* out) {
  out->set_version(s.version);
  out->set_active(s.active);
  out->set_loaded(s.loaded != nullptr);
  if (s.loaded) {
    out->set_variant(s.loaded->info().variant);
    out->set_fps(s.loaded->info().fps);
    out->set_sessions(s.loaded->sessions.load());
  }
  fill_data_sources(s.loaded ? s.loaded->info().data_sources : s.data_sources, out);
}

void fill_detail(const Runtime& rt, const std::shared_ptr<LoadedModel>& model,
                 v1::ModelDetail* out) {
  ModelRegistry& registry = rt.registry;
  VersionStatus status;
  status.version = model->version;
  status.loaded = model;
  auto active = registry.active();
  status.active = active && active->version == model->version;
  fill_summary(status, out->mutable_summary());
  fill_model_detail(model->info(), out);
  if (!rt.jobs) return;
  if (const auto job = rt.jobs->latest_evaluation(model->version)) {
    auto* e = out->mutable_latest_evaluation();
    e->set_job_id(job->id());
    e->set_ended_unix(job->ended_unix());
    e->set_report_markdown(job->report_markdown());
    e->set_report_dir(job->report_dir());
  }
}

}  // namespace

grpc::ServerBidiReactor<v1::StreamRequest, v1::StreamResponse>* MotionSynthesisService::Stream(
    grpc::CallbackServerContext* ctx) {
  return StreamCall::start<StreamCall>(rt_, ctx);
}

grpc::ServerBidiReactor<v1::GroupRequest, v1::GroupResponse>* MotionSynthesisService::StreamGroup(
    grpc::CallbackServerContext* ctx) {
  return GroupCall::start<GroupCall>(rt_, ctx);
}

grpc::ServerWriteReactor<v1::GenerateResponse>* MotionSynthesisService::Generate(
    grpc::CallbackServerContext* ctx, const v1::GenerateRequest* request) {
  return GenerateCall::create(rt_, ctx, request);
}

grpc::ServerUnaryReactor* ModelsService::List(grpc::CallbackServerContext* ctx,
                                              const v1::ListModelsRequest*,
                                              v1::ListModelsResponse* response) {
  auto* reactor = ctx->DefaultReactor();
  for (const auto& s : rt_.registry.list()) fill_summary(s, response->add_models());
  if (auto active = rt_.registry.active()) response->set_active_version(active->version);
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* ModelsService::Get(grpc::CallbackServerContext* ctx,
                                             const v1::GetModelRequest* request,
                                             v1::ModelDetail* response) {
  auto* reactor = ctx->DefaultReactor();
  grpc::Status status;
  try {
    fill_detail(rt_, rt_.registry.get(request->version()), response);
  } catch (...) {
    status = current_exception_status();
  }
  reactor->Finish(status);
  return reactor;
}

grpc::ServerUnaryReactor* ModelsService::Activate(grpc::CallbackServerContext* ctx,
                                                  const v1::ActivateModelRequest* request,
                                                  v1::ActivateModelResponse* response) {
  auto* reactor = ctx->DefaultReactor();
  if (grpc::Status denied = rt_.admin.check(*ctx); !denied.ok()) {
    reactor->Finish(denied);
    return reactor;
  }
  if (request->version().empty()) {
    reactor->Finish({grpc::StatusCode::INVALID_ARGUMENT, "version: required"});
    return reactor;
  }
  std::thread([this, reactor, request, response] {
    grpc::Status status;
    try {
      response->set_previous_version(rt_.registry.activate(request->version()));
      fill_detail(rt_, rt_.registry.active(), response->mutable_model());
    } catch (...) {
      status = current_exception_status();
      if (status.error_code() != grpc::StatusCode::INTERNAL)
        status = grpc::Status(status.error_code(), "version: " + status.error_message());
    }
    reactor->Finish(status);
  }).detach();
  return reactor;
}

}  // namespace motion::server
