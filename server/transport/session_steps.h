#pragma once
// The steps of a streamed session that a Stream call and a StreamGroup's session share: the
// open (checks, the generator's start state, an id under the session cap), its header, each
// frame, steering, and the bookkeeping at the end. Who writes the messages is the caller's.
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "motion/v1/motion.pb.h"
#include "server/engine/live_session.h"
#include "server/engine/scheduler.h"
#include "server/transport/requests.h"
#include "server/transport/runtime.h"

namespace motion::server {

// An open session: what its header says and what the scheduler runs.
struct OpenedSession {
  OpenParams params;
  std::shared_ptr<LoadedModel> model;
  StyleMode style = StyleMode::kCurrent;
  OutputFormat generator_format = OutputFormat::kChannels;  // generator_format(), requests.h
  uint64_t rng_seed = 0;
  ControlTarget start_control;  // steerable models: the target after open.control
  std::string id;
  std::shared_ptr<Session> session;
};

// Checks `open`, makes the start state and registers `live` under a fresh id; throws with the
// field named (RESOURCE_EXHAUSTED at the session cap). Frames start with start_frames. `group`:
// the StreamGroup call it belongs to (SessionOptions::group), if any.
OpenedSession open_session(Runtime& rt, const v1::OpenSession& open,
                           std::shared_ptr<LiveSession> live, std::weak_ptr<FrameSink> sink,
                           const void* group = nullptr);
void fill_header(const OpenedSession& s, double requested_fps, v1::SessionHeader* out);
// Counted, logged and handed to the scheduler, which produces the frames from here on.
void start_frames(Runtime& rt, const OpenedSession& s, const std::string& peer);

// A frame's fields but sent_time and dropped_frames (set when it is written).
void fill_frame(const GeneratedFrame& frame, double model_fps, v1::Frame* out);
// `newer` replaces a waiting frame whose root motion was `older`: the dropped frame's motion
// goes into the newer one's, so an engine integrating the frames it gets loses none of the path.
void fold_root_motion(const v1::RootMotion& older, const OpenedSession& s, v1::Frame* newer);
void set_timestamp(google::protobuf::Timestamp* t, std::chrono::system_clock::time_point when);
// A paced frame's lateness, counted when it is handed to gRPC.
void observe_lateness(Metrics& metrics, Clock::time_point due);
// The first frame made with a control command (GeneratedFrame::commanded; none: the epoch):
// the command's latency to the transport, frames waiting before it included.
void observe_control_latency(Metrics& metrics, Clock::time_point commanded);

// A command after the open: refuses an empty one and open (a session opens once).
void check_command(const v1::StreamRequest& request);
// Applies pause, resume, set_noise_scale, set_control or reseed (throws on a bad field); stop is the
// caller's, it ends the session.
void steer(Runtime& rt, const OpenedSession& s, const v1::StreamRequest& request);
const char* command_name(v1::StreamRequest::CommandCase command);

// Frees the session in the scheduler and the manager, counts and logs its end.
void end_session(Runtime& rt, const OpenedSession& s, const std::string& why, int64_t sent,
                 int64_t dropped);

}  // namespace motion::server
