// motionctl: command-line client of motion-server (stream, generate, models, health, train,
// evaluate, jobs).
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <thread>
#include <type_traits>

#include "client/bvh_text.h"
#include "client/connection.h"
#include "client/control_script.h"
#include "client/glb_file.h"
#include "client/jobs_client.h"
#include "client/licence_text.h"
#include "client/output_options.h"
#include "client/seed_spec.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "motion/v1/models.grpc.pb.h"
#include "motion/v1/motion.grpc.pb.h"

namespace v1 = motion::v1;
using motion::client::describe;
using motion::client::exit_code;

namespace {

struct StreamArgs {
  int64_t frames = 300;
  double fps = 0;
  float noise = 1;
  std::string seed = "random";
  uint64_t rng_seed = 0;
  std::string model;
  std::string format = "channels";
  std::string style;
  std::string out;
  int reconnect = 0;
  std::string token;  // the server's stream token, if it has one
  motion::client::OutputArgs output;
  motion::client::ControlArgs control;
};

struct GenerateArgs {
  int count = 4;
  int frames = 300;
  float noise = 1;
  std::string seed = "random";
  uint64_t rng_seed = 0;
  std::string model;
  std::string out_dir = ".";
  std::string format = "bvh";
  std::string style;
  std::string token;
  motion::client::OutputArgs output;
  motion::client::ControlArgs control;
};

int fail(const std::string& what, const grpc::Status& status) {
  std::cerr << "motionctl: " << what << ": " << describe(status) << "\n";
  return exit_code(status);
}

bool write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) std::cerr << "motionctl: cannot write " << path << "\n";
  return static_cast<bool>(out);
}

// An in-place sequence's root motion as CSV beside its file (sequence_000.root_motion.csv).
bool write_root_motion(const std::string& path, const v1::Sequence& sequence) {
  std::string csv = motion::client::root_motion_csv_header();
  for (int i = 0; i < sequence.root_motion_size(); ++i)
    csv += motion::client::root_motion_csv_line(i, sequence.root_motion(i));
  const std::string csv_path = std::filesystem::path(path).replace_extension(".root_motion.csv").string();
  if (!write_file(csv_path, csv)) return false;
  std::cout << csv_path << '\n';
  return true;
}

// The flags of the output space, on stream and generate.
void add_output_flags(CLI::App* cmd, motion::client::OutputArgs& a) {
  cmd->add_option("--root-motion", a.root_motion,
                  "world | in_place (root translation and turning sent as root motion)")
      ->capture_default_str();
  cmd->add_option("--up", a.up, "up axis: y | z (default y)");
  cmd->add_option("--facing", a.facing, "facing axis, perpendicular to up: +x -x +y -y +z -z "
                                        "(default +z for y up, -y for z up)");
  cmd->add_option("--unit", a.unit, "cm | m (default: the skeleton's for channels, m for positions)");
  cmd->add_option("--target-rig", a.target_rig,
                  "retarget onto a rig: a preset (mixamo) or a BVH file of the rig in its rest pose");
  cmd->add_option("--joint-map", a.joint_map,
                  "with --target-rig: a file of 'rig_joint model_joint' lines overriding the name tables");
}

// Opens `open` on `channel` and hands every frame to `on_frame`; `skip_seed_frame` drops frame
// 0 (after a reconnection it repeats the pose we sent as the seed). The first header received is
// kept in `header`; a later leg must have the same channel count.
grpc::Status stream_leg(const std::shared_ptr<grpc::Channel>& channel, const v1::StreamRequest& open,
                        const std::string& token, bool skip_seed_frame, v1::SessionHeader& header,
                        bool& have_header, const std::function<void(const v1::Frame&)>& on_frame) {
  auto stub = v1::MotionSynthesis::NewStub(channel);
  grpc::ClientContext ctx;
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  auto stream = stub->Stream(&ctx);
  stream->Write(open);
  v1::StreamResponse msg;
  while (stream->Read(&msg)) {
    if (msg.has_header()) {
      const auto& h = msg.header();
      std::cerr << fmt::format("session {} model {} ({} values per frame, model fps {})\n",
                               h.session_id(), h.model_version(), h.value_names_size(), h.model_fps());
      if (!have_header)
        std::cerr << motion::client::non_commercial_notice(h.model_version(), h.data_sources(), h.commercial_use())
                  << motion::client::retargeting_line(h.retargeting());
      if (have_header && h.value_names_size() != header.value_names_size()) {
        ctx.TryCancel();
        stream->Finish();
        return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                            fmt::format("the new session has {} values per frame, the old one {}",
                                        h.value_names_size(), header.value_names_size()));
      }
      if (!have_header) header = h;
      have_header = true;
    } else if (msg.has_frame()) {
      if (!(skip_seed_frame && msg.frame().index() == 0)) on_frame(msg.frame());
    } else if (msg.has_end()) {
      stream->WritesDone();
    }
  }
  return stream->Finish();
}

// The model's frame rate (Models.Get), to turn a control script's seconds into frames.
double model_fps(const std::shared_ptr<grpc::Channel>& channel, const std::string& version) {
  auto stub = v1::Models::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  v1::GetModelRequest req;
  req.set_version(version);
  v1::ModelDetail detail;
  const grpc::Status status = stub->Get(&ctx, req, &detail);
  if (!status.ok()) throw std::runtime_error("--control-script: models get " + version + ": " + describe(status));
  return detail.summary().fps();
}

// --heading/--speed/--gait/--style NAME (a session's open.control; a Generate's are the caller's),
// then the script's controls.
template <class Request>
void add_controls(const std::shared_ptr<grpc::Channel>& channel, const std::string& model,
                  motion::client::ControlArgs control, Request* out) {
  if constexpr (std::is_same_v<Request, v1::OpenSession>)
    if (!control.empty()) *out->mutable_control() = motion::client::to_control(control);
  if (control.script.empty()) return;
  for (auto& t : motion::client::read_control_script(control.script, model_fps(channel, model)))
    *out->add_controls() = std::move(t);
}

// The open message of `stream`'s flags.
v1::StreamRequest stream_open(const StreamArgs& a) {
  v1::StreamRequest open;
  auto* o = open.mutable_open();
  o->set_model_version(a.model);
  *o->mutable_seed() = motion::client::parse_seed(a.seed);
  o->set_rng_seed(a.rng_seed);
  o->set_fps(a.fps);
  o->set_noise_scale(a.noise);
  // glb: channels, which we write as glTF.
  o->set_format(a.format == "glb" ? v1::OUTPUT_FORMAT_CHANNELS : motion::client::parse_format(a.format));
  o->set_style(motion::client::parse_style(a.style));
  o->set_max_frames(a.frames);
  *o->mutable_output() = motion::client::parse_output(a.output);
  return open;
}

// Why `stream`'s flags do not go together, or "".
std::string stream_flags_error(const StreamArgs& a, const v1::OpenSession& o) {
  const bool channels = o.format() == v1::OUTPUT_FORMAT_CHANNELS;
  if (!a.out.empty() && !channels) return "--out writes BVH or glTF, which needs --format channels or glb";
  if (a.format == "glb" && (a.out.empty() || o.output().up_axis() == v1::AXIS_POSITIVE_Z))
    return "--format glb writes the --out file in glTF's axes: it needs --out FILE and y up (no --up z)";
  if (!a.out.empty() && a.frames <= 0) return "--out needs --frames > 0";
  if (a.reconnect > 0 && (!channels || !motion::client::is_default(o.output())))
    return "--reconnect seeds the new session with the last pose, which needs --format channels in "
           "the model's own space (no --root-motion, --up, --facing, --unit)";
  return "";
}

// One frame as a line of text: index, time, values, and an in-place frame's root motion.
void print_frame(int64_t index, const v1::Frame& f, double model_fps) {
  std::cout << fmt::format("{} {:.4f}", index, index / model_fps);
  for (float v : f.values()) std::cout << fmt::format(" {:.6g}", v);
  if (f.has_root_motion())
    std::cout << fmt::format(" root_motion {:.6g} {:.6g} {:.6g} {:.6g} {:.6g}", f.root_motion().dt(),
                             f.root_motion().velocity_x(), f.root_motion().velocity_y(),
                             f.root_motion().velocity_z(), f.root_motion().turn_rate());
  std::cout << '\n';
}

int run_stream(const std::shared_ptr<grpc::Channel>& channel, StreamArgs a) {
  motion::client::take_motion_style(a.style, a.control);
  v1::StreamRequest open = stream_open(a);
  auto* o = open.mutable_open();
  add_controls(channel, a.model, a.control, o);
  const bool glb = a.format == "glb";
  if (const std::string error = stream_flags_error(a, *o); !error.empty()) {
    std::cerr << "motionctl: " << error << "\n";
    return 2;
  }

  v1::SessionHeader header;
  bool have_header = false;
  std::vector<float> values;           // --out: every frame received
  std::vector<float> last, previous;   // the last two poses: the seed of a reconnection
  std::string root_csv = motion::client::root_motion_csv_header();  // --root-motion-out
  int64_t frames = 0, dropped = 0;
  int64_t base = 0, last_index = -1;   // a reconnection's frame i is the motion's frame base + i
  auto on_frame = [&](const v1::Frame& f) {
    // Gaps in the indices are frames the server dropped; counted here so that a leg that died
    // without its SessionEnd counts too.
    if (last_index >= 0) dropped += base + f.index() - last_index - 1;
    last_index = base + f.index();
    if (a.out.empty()) {
      if (frames == 0) {
        std::cout << "# index time";
        for (const auto& n : header.value_names()) std::cout << ' ' << n;
        std::cout << '\n';
      }
      print_frame(last_index, f, header.model_fps());
    } else {
      values.insert(values.end(), f.values().begin(), f.values().end());
    }
    previous.swap(last);
    last.assign(f.values().begin(), f.values().end());
    if (f.has_root_motion()) root_csv += motion::client::root_motion_csv_line(last_index, f.root_motion());
    ++frames;
  };
  auto write_bvh = [&] {
    if (glb)
      return write_file(a.out, motion::client::glb_file(header.skeleton(), values, header.model_fps(),
                                                        header.data_sources()));
    return write_file(a.out, motion::client::bvh_text(header.skeleton().bvh_hierarchy(),
                                                      header.skeleton().channel_names_size(), values,
                                                      header.model_fps()));
  };

  grpc::Status status;
  for (int attempt = 0;; ++attempt) {
    status = stream_leg(channel, open, a.token, frames > 0, header, have_header, on_frame);
    if (status.ok() || status.error_code() != grpc::StatusCode::UNAVAILABLE || attempt >= a.reconnect)
      break;
    // Continue on whichever replica the channel picks, from the last pose received.
    std::cerr << fmt::format("motionctl: stream: {} after {} frames; reconnecting ({} of {})\n",
                             describe(status), frames, attempt + 1, a.reconnect);
    if (frames > 0) {
      auto* pose = o->mutable_seed()->mutable_pose();
      pose->mutable_values()->Assign(last.begin(), last.end());
      pose->mutable_previous_values()->Assign(previous.begin(), previous.end());
      if (frames == 1) pose->clear_previous_values();
      o->set_rng_seed(header.rng_seed());
      // The new session's frame 0 is the seed pose itself (our frame last_index), which we skip.
      base = last_index;
      if (a.frames > 0) o->set_max_frames(a.frames - last_index);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min(2000, 200 * (attempt + 1))));
  }
  if (!a.output.root_motion_out.empty() && !write_file(a.output.root_motion_out, root_csv)) return 1;
  if (!status.ok()) {
    // What we received is kept: a valid BVH of the frames so far.
    if (!a.out.empty() && frames > 0 && write_bvh())
      std::cerr << fmt::format("motionctl: stream ended early; wrote the {} frames received (of {}) to {}\n",
                               frames, a.frames, a.out);
    return fail("stream", status);
  }
  if (!a.out.empty()) {
    if (!write_bvh()) return 1;
    std::cerr << fmt::format("wrote {} frames to {}\n", frames, a.out);
  }
  if (dropped > 0) std::cerr << fmt::format("{} frames dropped (reader too slow)\n", dropped);
  return 0;
}

int run_generate(const std::shared_ptr<grpc::Channel>& channel, GenerateArgs a) {
  motion::client::take_motion_style(a.style, a.control);
  v1::GenerateRequest req;
  req.set_style(motion::client::parse_style(a.style));
  // A Generate's controls are all timed: the flags' at frame 0, then the script's.
  if (!a.control.empty()) *req.add_controls()->mutable_control() = motion::client::to_control(a.control);
  add_controls(channel, a.model, a.control, &req);
  req.set_model_version(a.model);
  *req.mutable_seed() = motion::client::parse_seed(a.seed);
  req.set_rng_seed(a.rng_seed);
  req.set_count(a.count);
  req.set_frames(a.frames);
  req.set_noise_scale(a.noise);
  req.set_format(v1::OUTPUT_FORMAT_CHANNELS);
  const bool glb = a.format == "glb";
  if (!glb && a.format != "bvh") {
    std::cerr << "motionctl: --format '" << a.format << "': expected bvh or glb\n";
    return 2;
  }
  req.set_bvh(!glb);
  req.set_glb(glb);
  *req.mutable_output() = motion::client::parse_output(a.output);
  std::error_code ec;
  std::filesystem::create_directories(a.out_dir, ec);
  if (ec) {
    std::cerr << "motionctl: --out-dir " << a.out_dir << ": " << ec.message() << "\n";
    return 1;
  }
  auto stub = v1::MotionSynthesis::NewStub(channel);
  grpc::ClientContext ctx;
  if (!a.token.empty()) ctx.AddMetadata("authorization", "Bearer " + a.token);
  auto reader = stub->Generate(&ctx, req);
  v1::GenerateResponse msg;
  int written = 0;
  while (reader->Read(&msg)) {
    if (msg.has_header()) {
      const auto& h = msg.header();
      std::cerr << motion::client::non_commercial_notice(h.model_version(), h.data_sources(), h.commercial_use())
                << motion::client::retargeting_line(h.retargeting());
    }
    if (!msg.has_sequence()) continue;
    const auto path = (std::filesystem::path(a.out_dir) /
                       fmt::format("sequence_{:03d}.{}", msg.sequence().index(), glb ? "glb" : "bvh"))
                          .string();
    const std::string& file = glb ? msg.sequence().glb() : msg.sequence().bvh();
    if (file.empty()) {
      std::cerr << "motionctl: the server sent no " << (glb ? "glTF" : "BVH")
                << " file (a server from before glTF output?)\n";
      ctx.TryCancel();
      reader->Finish();
      return 1;
    }
    if (!write_file(path, file)) {
      ctx.TryCancel();
      reader->Finish();
      return 1;
    }
    std::cout << path << '\n';
    if (msg.sequence().root_motion_size() > 0 && !write_root_motion(path, msg.sequence())) {
      ctx.TryCancel();
      reader->Finish();
      return 1;
    }
    ++written;
  }
  const grpc::Status status = reader->Finish();
  if (!status.ok()) return fail("generate", status);
  std::cerr << fmt::format("wrote {} {} files to {}\n", written, glb ? "glTF" : "BVH", a.out_dir);
  return 0;
}

void add_control_flags(CLI::App* cmd, motion::client::ControlArgs& a) {
  cmd->add_option("--heading", a.heading, "steerable models: desired heading, degrees about up from the facing axis, "
                                          "counterclockwise seen from above");
  cmd->add_option("--speed", a.speed, "steerable models: desired speed, m/s (ModelDetail.control's range)");
  cmd->add_option("--gait", a.gait, "steerable models: a gait (walk, run, ...): its median speed");
  cmd->add_option("--path", a.path, "steerable models: walk to waypoints 'X,Y,Z[@SPEED];...' in the output's axes "
                                    "and unit (the up coordinate is ignored), in order");
  cmd->add_option("--control-script", a.script,
                  "steerable models: lines 'SECONDS field=value ...' (heading, speed, gait, style, path) applied at "
                  "their frames, so the same seed and script give the same motion")
      ->check(CLI::ExistingFile);
}

void print_summary(const v1::ModelSummary& s) {
  std::cout << fmt::format("{:<20} {:<7} {:<7} {:<8} {:>6} {:>8}  {}\n", s.version(),
                           s.active() ? "active" : "", s.loaded() ? "loaded" : "", s.variant(),
                           s.fps() > 0 ? fmt::format("{:g}", s.fps()) : "", s.sessions(),
                           motion::client::licence_column(s.data_sources()));
}

void print_detail(const v1::ModelDetail& d) {
  print_summary(d.summary());
  const auto& sk = d.skeleton();
  std::cout << fmt::format("joints {}  channels {}  features {}  unit {} m  default style {}\n",
                           sk.joint_names_size(), sk.channel_names_size(), d.feature_names_size(),
                           sk.unit_metres(), v1::StyleMode_Name(d.default_style()));
  std::cout << "seed trials:";
  for (const auto& t : d.seed_trials()) std::cout << fmt::format(" {}({})", t.trial(), t.frames());
  std::cout << '\n' << motion::client::data_source_lines(d.data_sources(), d.commercial_use());
  if (!d.has_control()) return;
  const v1::ControlRange& c = d.control();
  std::cout << fmt::format("steerable: speed {:.2f}-{:.2f} m/s, turns up to {:.0f} deg/s, gaits", c.speed_min_mps(),
                           c.speed_max_mps(), c.max_turn_rate_deg_s());
  for (const auto& g : c.gaits()) std::cout << fmt::format(" {}({:.2f} m/s)", g.name(), g.speed_mps());
  if (c.motion_styles_size() > 0) std::cout << ", styles " << fmt::format("{}", fmt::join(c.motion_styles(), " "));
  std::cout << '\n';
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"motionctl: client of motion-server"};
  app.require_subcommand(1);
  motion::client::ConnectionOptions conn;
  app.add_option("--server", conn.server, "server address HOST:PORT")->capture_default_str();
  app.add_flag("--tls", conn.tls, "use TLS");
  app.add_option("--ca-cert", conn.ca_cert, "PEM root certificates for TLS")->check(CLI::ExistingFile);
  app.add_option("--tls-server-name", conn.tls_override, "expected certificate name");
  app.add_option("--lb-policy", conn.lb_policy,
                 "gRPC load balancing over the addresses --server resolves to (default pick_first)")
      ->check(CLI::IsMember({"pick_first", "round_robin"}));
  double timeout = 0;
  app.add_option("--timeout", timeout, "seconds before models/health/jobs calls give up (0: 10)");
  std::string token_file;
  app.add_option("--token-file", token_file,
                 "admin bearer token (jobs, models activate) when the server has one")
      ->check(CLI::ExistingFile);
  std::string stream_token_file;
  app.add_option("--stream-token-file", stream_token_file,
                 "bearer token of stream and generate when the server has one")
      ->check(CLI::ExistingFile);

  StreamArgs s;
  auto* stream = app.add_subcommand("stream", "open a session; print frames or write --out BVH");
  stream->add_option("--frames", s.frames, "frames to receive (0: until interrupted)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  stream->add_option("--fps", s.fps, "pace (0: as fast as we read)")->capture_default_str();
  stream->add_option("--noise", s.noise, "latent noise scale")->capture_default_str();
  stream->add_option("--seed", s.seed, "random | TRIAL | TRIAL:FRAME")->capture_default_str();
  stream->add_option("--rng-seed", s.rng_seed, "noise seed (0: server picks)");
  stream->add_option("--model", s.model, "model version (default: active)");
  stream->add_option("--format", s.format,
                     "channels | positions | features | glb (channels, --out written as glTF 2.0 binary)")
      ->capture_default_str();
  stream->add_option("--style", s.style,
                     "ones | current: the AdaIN style input (default: the model's); any other name: a motion "
                     "style of a steerable model (ModelDetail.control)");
  add_control_flags(stream, s.control);
  stream->add_option("--out", s.out, "write the frames as a BVH file");
  add_output_flags(stream, s.output);
  stream->add_option("--root-motion-out", s.output.root_motion_out,
                     "write the in-place root motion as CSV (index,dt,velocity_x,y,z,turn_rate)");
  stream->add_option("--reconnect", s.reconnect,
                     "on UNAVAILABLE, reopen up to N times seeded with the last pose (channels only)")
      ->check(CLI::NonNegativeNumber);

  GenerateArgs g;
  auto* generate = app.add_subcommand("generate", "N sequences as BVH or glTF files into a folder");
  generate->add_option("--count", g.count, "sequences")->capture_default_str();
  generate->add_option("--frames", g.frames, "frames per sequence")->capture_default_str();
  generate->add_option("--noise", g.noise, "latent noise scale")->capture_default_str();
  generate->add_option("--seed", g.seed, "random | TRIAL | TRIAL:FRAME")->capture_default_str();
  generate->add_option("--rng-seed", g.rng_seed, "noise seed of sequence 0 (0: server picks)");
  generate->add_option("--model", g.model, "model version (default: active)");
  generate->add_option("--out-dir", g.out_dir, "output folder")->capture_default_str();
  generate->add_option("--format", g.format, "bvh | glb (glTF 2.0 binary)")->capture_default_str();
  generate->add_option("--style", g.style, "as stream's --style");
  add_control_flags(generate, g.control);
  add_output_flags(generate, g.output);

  auto* models = app.add_subcommand("models", "list, describe or activate model versions");
  models->require_subcommand(1);
  auto* list = models->add_subcommand("list", "every version under the models root");
  std::string version;
  auto* get = models->add_subcommand("get", "one version in detail (default: active)");
  get->add_option("version", version, "model version");
  auto* activate = models->add_subcommand("activate", "make a version the one new sessions get");
  activate->add_option("version", version, "model version")->required();

  v1::StartTrainingRequest train_req;
  std::vector<std::string> labels;
  bool watch_job = false;
  auto* train = app.add_subcommand("train", "train a new model version on the server (a job)");
  train->add_option("--dataset", *train_req.mutable_dataset(), "folder under the server's data root")
      ->required();
  train->add_option("--version", *train_req.mutable_version(), "name of the new version")->required();
  train->add_option("--release", *train_req.mutable_release(), "data release (mb, daz, asfamc, ...)");
  train->add_option("--labels", labels, "labels to train on")->delimiter(',');
  train->add_option("--base-config", *train_req.mutable_base_config(),
                    "config name in the server's configs directory (e.g. default)");
  std::string config_file;
  train->add_option("--config", config_file, "TOML file of overrides ([data], [model], [train])")
      ->check(CLI::ExistingFile);
  int32_t steps = 0, threads = 0;
  uint64_t seed = 0;
  train->add_option("--steps", steps, "optimisation steps (0: the config's)");
  train->add_option("--seed", seed, "seed (0: the config's)");
  train->add_option("--threads", threads, "the job's threads (0: 1)");
  train->add_option("--from", *train_req.mutable_from_version(), "fine-tune this model version");
  bool activate_version = false, quick_gate = false;
  train->add_flag("--activate", activate_version,
                  "once registered, activate the version if it passes the server's bars (motion-eval gate)");
  train->add_flag("--quick-gate", quick_gate, "gate on 4 rollouts of 20 s (smoke runs)");
  train->add_flag("--watch", watch_job, "follow the job with a progress bar until it ends");

  v1::StartEvaluationRequest eval_req;
  auto* evaluate = app.add_subcommand("evaluate", "a motion-eval report of a model version (a job)");
  evaluate->add_option("version", *eval_req.mutable_version(), "model version")->required();
  evaluate->add_option("--split", *eval_req.mutable_split(), "validation | test");
  int32_t rollouts = 0, eval_threads = 0;
  double seconds = 0;
  uint64_t eval_seed = 0;
  bool quick = false;
  evaluate->add_option("--rollouts", rollouts, "rollouts (0: motion-eval's default)");
  evaluate->add_option("--seconds", seconds, "seconds per rollout (0: default)");
  evaluate->add_option("--seed", eval_seed, "seed of the sessions' noise");
  evaluate->add_option("--threads", eval_threads, "the job's threads (0: 1)");
  evaluate->add_option("--dataset", *eval_req.mutable_dataset(), "folder under the data root (default: the model's data)");
  evaluate->add_flag("--quick", quick, "4 rollouts of 20 s");
  evaluate->add_flag("--watch", watch_job, "wait for the report and print it");

  auto* jobs = app.add_subcommand("jobs", "list, inspect, watch, cancel or resume jobs");
  jobs->require_subcommand(1);
  std::string job_id, state_filter, kind_filter;
  auto* jobs_list = jobs->add_subcommand("list", "jobs, oldest first");
  jobs_list->add_option("--state", state_filter, "queued | running | succeeded | failed | cancelled | interrupted");
  jobs_list->add_option("--kind", kind_filter, "training | evaluation");
  auto* jobs_get = jobs->add_subcommand("get", "one job (an evaluation's report included)");
  auto* jobs_watch = jobs->add_subcommand("watch", "follow a job until it ends");
  auto* jobs_cancel = jobs->add_subcommand("cancel", "stop a job (training keeps its last checkpoint)");
  auto* jobs_resume = jobs->add_subcommand("resume", "queue an interrupted or cancelled job again");
  jobs_resume->add_flag("--watch", watch_job, "follow it until it ends");
  for (auto* cmd : {jobs_get, jobs_watch, jobs_cancel, jobs_resume})
    cmd->add_option("id", job_id, "job id")->required();

  std::string service;
  auto* health = app.add_subcommand("health", "print SERVING / NOT_SERVING (exit 0 only if serving)");
  health->add_option("--service", service, "service name (default: the whole server)");

  CLI11_PARSE(app, argc, argv);
  try {
    auto channel = motion::client::make_channel(conn);
    auto deadline = [&](grpc::ClientContext& ctx) {
      ctx.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(static_cast<int64_t>((timeout > 0 ? timeout : 10) * 1000)));
    };
    const std::string token = token_file.empty() ? "" : motion::client::read_token_file(token_file);
    const motion::client::JobsClient jobs_client{channel, token, timeout > 0 ? timeout : 10};
    if (*train) {
      for (const auto& l : labels) train_req.add_labels(l);
      if (!config_file.empty()) {
        std::ifstream in(config_file);
        std::ostringstream text;
        text << in.rdbuf();
        train_req.set_config_toml(text.str());
      }
      train_req.set_steps(steps);
      train_req.set_seed(seed);
      train_req.set_threads(threads);
      train_req.set_activate(activate_version);
      train_req.set_quick_gate(quick_gate);
      return jobs_client.train(train_req, watch_job);
    }
    if (*evaluate) {
      eval_req.set_rollouts(rollouts);
      eval_req.set_seconds(seconds);
      eval_req.set_seed(eval_seed);
      eval_req.set_threads(eval_threads);
      eval_req.set_quick(quick);
      return jobs_client.evaluate(eval_req, watch_job);
    }
    if (*jobs) {
      if (*jobs_list) return jobs_client.list(state_filter, kind_filter);
      if (*jobs_get) return jobs_client.get(job_id);
      if (*jobs_watch) return jobs_client.watch(job_id);
      if (*jobs_cancel) return jobs_client.cancel(job_id);
      return jobs_client.resume(job_id, watch_job);
    }
    if (!stream_token_file.empty()) s.token = g.token = motion::client::read_token_file(stream_token_file);
    if (*stream) return run_stream(channel, s);
    if (*generate) return run_generate(channel, g);
    if (*models) {
      auto stub = v1::Models::NewStub(channel);
      grpc::ClientContext ctx;
      deadline(ctx);
      if (*list) {
        v1::ListModelsResponse resp;
        auto status = stub->List(&ctx, v1::ListModelsRequest(), &resp);
        if (!status.ok()) return fail("models list", status);
        std::cout << fmt::format("{:<20} {:<7} {:<7} {:<8} {:>6} {:>8}  {}\n", "VERSION", "ACTIVE",
                                 "LOADED", "VARIANT", "FPS", "SESSIONS", "LICENCE");
        for (const auto& m : resp.models()) print_summary(m);
        return 0;
      }
      if (*get) {
        v1::GetModelRequest req;
        req.set_version(version);
        v1::ModelDetail resp;
        auto status = stub->Get(&ctx, req, &resp);
        if (!status.ok()) return fail("models get", status);
        print_detail(resp);
        return 0;
      }
      v1::ActivateModelRequest req;
      req.set_version(version);
      if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
      v1::ActivateModelResponse resp;
      if (timeout <= 0) ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::minutes(2));
      auto status = stub->Activate(&ctx, req, &resp);
      if (!status.ok()) return fail("models activate", status);
      std::cout << fmt::format("active: {} (was {})\n", resp.model().summary().version(),
                               resp.previous_version().empty() ? "none" : resp.previous_version());
      return 0;
    }
    if (*health) {
      auto stub = grpc::health::v1::Health::NewStub(channel);
      grpc::ClientContext ctx;
      deadline(ctx);
      grpc::health::v1::HealthCheckRequest req;
      req.set_service(service);
      grpc::health::v1::HealthCheckResponse resp;
      auto status = stub->Check(&ctx, req, &resp);
      if (!status.ok()) return fail("health", status);
      std::cout << grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status()) << '\n';
      return resp.status() == grpc::health::v1::HealthCheckResponse::SERVING ? 0 : 3;
    }
  } catch (const std::exception& e) {
    std::cerr << "motionctl: " << e.what() << "\n";
    return 2;
  }
  return 1;
}
