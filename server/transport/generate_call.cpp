#include "server/transport/generate_call.h"

#include <spdlog/spdlog.h>

#include "model/data/bvh.h"
#include "model/data/gltf.h"
#include "server/transport/convert.h"
#include "server/transport/requests.h"
#include "server/transport/rpc_metrics.h"
#include "server/transport/status.h"

namespace motion::server {
namespace {

// Routes one sequence's frames to its call (the call may already be gone).
class SequenceSink : public FrameSink {
 public:
  SequenceSink(std::weak_ptr<GenerateCall> call, int index) : call_(std::move(call)), index_(index) {}
  void on_frame(const GeneratedFrame& frame) override {
    if (auto c = call_.lock()) c->on_frame(index_, frame);
  }
  void on_end(bool error, const std::string& message) override {
    if (auto c = call_.lock()) c->on_end(index_, error, message);
  }

 private:
  std::weak_ptr<GenerateCall> call_;
  int index_;
};

}  // namespace

GenerateCall* GenerateCall::create(Runtime& rt, grpc::CallbackServerContext* ctx,
                                   const v1::GenerateRequest* request) {
  auto call = std::make_shared<GenerateCall>(rt, ctx);
  call->self_ = call;
  if (grpc::Status refused = admit(rt, *ctx); !refused.ok()) {
    call->finish(refused);
    return call.get();
  }
  try {
    call->start(*request);
  } catch (...) {
    call->finish(current_exception_status());
  }
  return call.get();
}

GenerateCall::GenerateCall(Runtime& rt, grpc::CallbackServerContext* ctx) : rt_(rt), ctx_(ctx) {}

void GenerateCall::start(const v1::GenerateRequest& req) {
  const GenerateParams p = check_generate(req, rt_.config);
  model_ = resolve_model(rt_.registry, req.model_version(), "model_version");
  const ModelInfo& info = model_->info();
  const StyleMode style = to_style(req.style(), info, "style");
  const Seed seed = to_seed(req.seed(), info, "seed");
  rng_seed_ = req.rng_seed() != 0 ? req.rng_seed() : random_rng_seed();
  frames_ = p.frames;
  bvh_ = p.bvh;
  glb_ = p.glb;
  data_sources_ = info.data_sources;
  remaining_ = p.count;
  buffers_.resize(p.count);
  root_motion_.resize(p.count);
  SessionOptions options;
  options.max_frames = p.frames;
  options.flow_controlled = false;
  {
    const auto probe = with_field("output", [&] { return make_output_transform(*model_, p.format, p.output); });
    options.controls = to_timed_controls(req.controls(), p.frames, info, point_space(p.output, p.format, probe.get()),
                                         "controls");
  }
  const OutputFormat made = generator_format(p.format, p.output);
  for (int i = 0; i < p.count; ++i) {
    // The generator checks the seed and noise scale again; its errors get "seed: ".
    SessionState state = with_field("seed", [&] {
      return model_->generator->start(seed, rng_seed_ + i, p.noise_scale, style, made);
    });
    auto output = with_field("output", [&] { return make_output_transform(*model_, p.format, p.output); });
    const size_t values_per_frame = value_names(info, output.get(), p.format).size();
    sinks_.push_back(std::make_shared<SequenceSink>(weak_from_this(), i));
    sessions_.push_back(std::make_shared<Session>(model_, std::move(state), options, sinks_.back(),
                                                  std::move(output)));
    buffers_[i].reserve(static_cast<size_t>(p.frames) * values_per_frame);
  }
  const OutputTransform* output = sessions_[0]->output();
  skeleton_ = output ? output->skeleton() : model_->skeleton;
  queue_header(p);
  spdlog::info("generate start peer={} model={} count={} frames={} bvh={} glb={}", ctx_->peer(),
               model_->version, p.count, p.frames, p.bvh, p.glb);
  rt_.scheduler.add(sessions_);
  pump();
}

void GenerateCall::queue_header(const GenerateParams& p) {
  const ModelInfo& info = model_->info();
  GenerateItem header;
  auto* h = header.message.mutable_header();
  h->set_model_version(model_->version);
  fill_skeleton(info, sessions_[0]->output(), h->mutable_skeleton());
  h->set_format(to_proto(p.format));
  for (const auto& n : value_names(info, sessions_[0]->output(), p.format)) h->add_value_names(n);
  fill_retargeting(sessions_[0]->output(), h);
  h->set_model_fps(info.fps);
  h->set_rng_seed(rng_seed_);
  fill_data_sources(info.data_sources, h);
  fill_output_space(p.output, p.format, h->skeleton().unit_metres(), h->mutable_output());
  if (info.control) fill_control_range(*info.control, h->mutable_control_range());
  std::lock_guard<std::mutex> lock(mu_);
  queue_.push_back(std::move(header));
}

void GenerateCall::on_frame(int sequence, const GeneratedFrame& frame) {
  std::vector<float> values;
  std::vector<RootMotion> root_motion;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finishing_) return;
    auto& buffer = buffers_[sequence];
    buffer.insert(buffer.end(), frame.values.begin(), frame.values.end());
    if (frame.root_motion) root_motion_[sequence].push_back(*frame.root_motion);
    if (frame.index + 1 < frames_) return;
    values = std::move(buffer);
    buffer = {};
    root_motion = std::move(root_motion_[sequence]);
  }
  GenerateItem out = sequence_item(sequence, std::move(values), std::move(root_motion));
  rt_.metrics.generate_sequences.Increment();
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finishing_) return;
    queue_.push_back(std::move(out));
    --remaining_;
  }
  pump();
}

GenerateItem GenerateCall::sequence_item(int sequence, std::vector<float> values,
                                         std::vector<RootMotion> root_motion) const {
  GenerateItem out;
  auto* s = out.message.mutable_sequence();
  s->set_index(sequence);
  s->set_rng_seed(rng_seed_ + sequence);
  s->set_frames(frames_);
  s->mutable_values()->Assign(values.begin(), values.end());
  for (const RootMotion& m : root_motion) fill_root_motion(m, s->add_root_motion());
  if (!bvh_ && !glb_) return out;
  Motion motion;
  motion.skeleton = skeleton_;
  motion.frame_time = 1.0 / model_->info().fps;
  motion.frames = frames_;
  motion.values.assign(values.begin(), values.end());
  if (bvh_) s->set_bvh(write_bvh(motion, 6));
  if (glb_) {
    GltfOptions options;
    options.data_sources = data_sources_;
    options.animation_name = "sequence_" + std::to_string(sequence);
    s->set_glb(write_glb(motion, options));
  }
  return out;
}

void GenerateCall::on_end(int sequence, bool error, const std::string& message) {
  if (error) finish({grpc::StatusCode::INTERNAL, "generator failed: " + message});
}

void GenerateCall::remove_sessions() {
  for (auto& s : sessions_) rt_.scheduler.remove(s.get());
}

void GenerateCall::finish(const grpc::Status& status) {
  bool first = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    first = begin_finish_locked(status);
    if (first && !status.ok()) queue_.clear();  // failed: what is still queued is not sent
  }
  if (first) remove_sessions();
  pump();  // also when already finishing: a failed write may be what it was waiting for
}

void GenerateCall::on_finish(const grpc::Status& status) { count_rpc(rt_.metrics, kGenerateMethod, status); }

void GenerateCall::OnWriteDone(bool ok) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    writing_ = false;
  }
  if (!ok) {
    finish({grpc::StatusCode::CANCELLED, "the client went away"});
    return;
  }
  pump();
}

void GenerateCall::OnCancel() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    queue_.clear();
  }
  finish({grpc::StatusCode::CANCELLED, "cancelled"});
}

void GenerateCall::OnDone() {
  remove_sessions();
  auto self = std::move(self_);  // may be the last reference: nothing may follow
}

}  // namespace motion::server
