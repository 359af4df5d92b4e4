#include "server/transport/session_steps.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "server/transport/convert.h"

namespace motion::server {
namespace {

std::chrono::system_clock::time_point to_wall(Clock::time_point t) {
  return std::chrono::system_clock::now() +
         std::chrono::duration_cast<std::chrono::system_clock::duration>(t - Clock::now());
}

const char* format_name(OutputFormat f) {
  switch (f) {
    case OutputFormat::kPositions: return "positions";
    case OutputFormat::kFeatures: return "features";
    default: return "channels";
  }
}

ResourceExhausted session_cap_reached(int max_sessions) {
  return ResourceExhausted("the server's session cap (" + std::to_string(max_sessions) +
                           ") is reached");
}

}  // namespace

const char* command_name(v1::StreamRequest::CommandCase c) {
  switch (c) {
    case v1::StreamRequest::kOpen: return "open";
    case v1::StreamRequest::kPause: return "pause";
    case v1::StreamRequest::kResume: return "resume";
    case v1::StreamRequest::kReseed: return "reseed";
    case v1::StreamRequest::kSetNoiseScale: return "set_noise_scale";
    case v1::StreamRequest::kStop: return "stop";
    case v1::StreamRequest::kSetControl: return "set_control";
    default: return "an empty or unknown command";
  }
}

// The cap is checked before the model is loaded or a state made, so a full server refuses
// cheaply, and again when the id is registered. The generator checks the seed and noise scale
// again; its errors get "open: ".
OpenedSession open_session(Runtime& rt, const v1::OpenSession& req,
                           std::shared_ptr<LiveSession> live, std::weak_ptr<FrameSink> sink,
                           const void* group) {
  OpenedSession s;
  s.params = check_open(req, rt.config);
  if (rt.sessions.size() >= static_cast<size_t>(rt.config.max_sessions))
    throw session_cap_reached(rt.config.max_sessions);
  s.model = resolve_model(rt.registry, req.model_version(), "open.model_version");
  const ModelInfo& info = s.model->info();
  s.style = to_style(req.style(), info, "open.style");
  const Seed seed = to_seed(req.seed(), info, "open.seed");
  s.rng_seed = req.rng_seed() != 0 ? req.rng_seed() : random_rng_seed();
  s.generator_format = generator_format(s.params.format, s.params.output);
  SessionState state = with_field("open", [&] {
    return s.model->generator->start(seed, s.rng_seed, s.params.noise_scale, s.style,
                                     s.generator_format);
  });
  auto output = with_field("open.output", [&] {
    return make_output_transform(*s.model, s.params.format, s.params.output);
  });
  const PointSpace points = point_space(s.params.output, s.params.format, output.get());
  const ControlRequest control = to_control(req.control(), info, points, "open.control");
  s.start_control = state.control;
  if (info.control) apply_control(*info.control, control, s.start_control);
  auto script = to_timed_controls(req.controls(), s.params.max_frames, info, points, "open.controls");
  s.id = rt.sessions.next_id();
  if (!rt.sessions.add(s.id, std::move(live))) throw session_cap_reached(rt.config.max_sessions);
  SessionOptions options;
  options.fps = s.params.fps;
  options.max_frames = s.params.max_frames;
  options.group = group;
  if (!control.empty()) options.controls = {{0, control}};
  for (auto& timed : script) options.controls.push_back(std::move(timed));
  s.session = std::make_shared<Session>(s.model, std::move(state), options, std::move(sink),
                                       std::move(output));
  return s;
}

void fill_header(const OpenedSession& s, double requested_fps, v1::SessionHeader* h) {
  const ModelInfo& info = s.model->info();
  h->set_session_id(s.id);
  h->set_model_version(s.model->version);
  fill_skeleton(info, s.session->output(), h->mutable_skeleton());
  h->set_format(to_proto(s.params.format));
  fill_output_space(s.params.output, s.params.format, h->skeleton().unit_metres(), h->mutable_output());
  for (const auto& n : value_names(info, s.session->output(), s.params.format)) h->add_value_names(n);
  fill_retargeting(s.session->output(), h);
  h->set_fps(requested_fps);
  h->set_model_fps(info.fps);
  h->set_rng_seed(s.rng_seed);
  h->set_style(to_proto(s.style));
  h->set_max_frames(s.params.max_frames);
  h->set_noise_scale(s.params.noise_scale);
  fill_data_sources(info.data_sources, h);
  if (info.control) {
    fill_control_range(*info.control, h->mutable_control_range());
    fill_control(s.start_control, *info.control, h->mutable_control());
  }
}

void start_frames(Runtime& rt, const OpenedSession& s, const std::string& peer) {
  s.model->sessions.fetch_add(1);
  rt.metrics.session_started();
  rt.metrics.sessions_active.Increment();
  spdlog::info("session {} start peer={} model={} fps={} format={} max_frames={} rng_seed={}", s.id,
               peer, s.model->version, s.params.fps, format_name(s.params.format),
               s.params.max_frames, s.rng_seed);
  rt.scheduler.add(s.session);
}

void set_timestamp(google::protobuf::Timestamp* t, std::chrono::system_clock::time_point when) {
  const auto ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(when.time_since_epoch()).count();
  t->set_seconds(ns / 1000000000);
  t->set_nanos(static_cast<int32_t>(ns % 1000000000));
}

void fill_frame(const GeneratedFrame& frame, double fps, v1::Frame* f) {
  f->set_index(frame.index);
  f->set_time_seconds(fps > 0 ? static_cast<double>(frame.index) / fps : 0);
  if (frame.paced)
    set_timestamp(f->mutable_due_time(), to_wall(frame.due));
  else
    f->clear_due_time();
  f->mutable_values()->Assign(frame.values.begin(), frame.values.end());
  if (frame.root_motion)
    fill_root_motion(*frame.root_motion, f->mutable_root_motion());
  else
    f->clear_root_motion();
}

void fold_root_motion(const v1::RootMotion& older, const OpenedSession& s, v1::Frame* newer) {
  if (!newer->has_root_motion()) return;
  const RootMotion folded = compose(from_proto(older), from_proto(newer->root_motion()),
                                    axis_vector(s.params.output.up));
  fill_root_motion(folded, newer->mutable_root_motion());
}

void observe_lateness(Metrics& metrics, Clock::time_point due) {
  metrics.frame_lateness_seconds.Observe(
      std::max(0.0, std::chrono::duration<double>(Clock::now() - due).count()));
}

void observe_control_latency(Metrics& metrics, Clock::time_point commanded) {
  if (commanded == Clock::time_point{}) return;
  metrics.control_latency_seconds.Observe(std::chrono::duration<double>(Clock::now() - commanded).count());
}

void check_command(const v1::StreamRequest& req) {
  if (req.command_case() == v1::StreamRequest::COMMAND_NOT_SET)
    throw InvalidArgument("command: the message holds no known command");
  if (req.command_case() == v1::StreamRequest::kOpen)
    throw InvalidArgument("open: the session is already open (open is only valid first)");
}

void steer(Runtime& rt, const OpenedSession& s, const v1::StreamRequest& req) {
  Scheduler& scheduler = rt.scheduler;
  const Session* key = s.session.get();
  switch (req.command_case()) {
    case v1::StreamRequest::kPause: scheduler.pause(key); return;
    case v1::StreamRequest::kResume: scheduler.resume(key); return;
    case v1::StreamRequest::kSetNoiseScale:
      scheduler.set_noise(key, to_noise_scale(true, req.set_noise_scale().noise_scale(),
                                              "set_noise_scale.noise_scale"));
      return;
    case v1::StreamRequest::kSetControl: {
      const v1::SetControl& c = req.set_control();
      const ControlRequest control =
          to_control(c.control(), s.model->info(), point_space(s.params.output, s.params.format, s.session->output()),
                     "set_control.control");
      if (c.has_at_frame() && c.at_frame() < 0)
        throw InvalidArgument("set_control.at_frame: " + std::to_string(c.at_frame()) + " is not a frame index");
      if (!control.empty()) scheduler.set_control(key, control, c.has_at_frame() ? c.at_frame() : Scheduler::kNextFrame);
      return;
    }
    case v1::StreamRequest::kReseed: {
      const ModelInfo& info = s.model->info();
      const Seed seed = to_seed(req.reseed().seed(), info, "reseed.seed");
      const uint64_t rng = req.reseed().rng_seed();
      // Style, format and the current noise scale carry over; the scheduler keeps the rng
      // stream when rng_seed is 0.
      SessionState state = with_field("reseed", [&] {
        return s.model->generator->start(seed, rng != 0 ? rng : 1, 1.0f, s.style, s.generator_format);
      });
      scheduler.reseed(key, std::move(state), rng == 0);
      return;
    }
    default: return;
  }
}

void end_session(Runtime& rt, const OpenedSession& s, const std::string& why, int64_t sent,
                 int64_t dropped) {
  rt.scheduler.remove(s.session.get());
  rt.sessions.remove(s.id);
  s.model->sessions.fetch_sub(1);
  rt.metrics.sessions_active.Decrement();
  rt.metrics.session_ended(why);
  spdlog::info("session {} end reason={} frames_sent={} dropped={} model={}", s.id, why, sent,
               dropped, s.model->version);
}

}  // namespace motion::server
