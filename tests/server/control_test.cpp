// Steering a character (Control): the ranges a steerable model lists, refused controls, and that a
// control reaches the network at the frame it names in a Stream, a StreamGroup and a Generate,
// exactly as a direct generator run with that control does. Whether the motion then turns and
// changes speed as asked is the trained model's property (motion-eval's turn report,
// docs/MODEL.md "Control"); a tiny model only shows that the control is read.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "model/runtime/native_generator.h"
#include "tests/run_tool.h"
#include "tests/temp_path.h"
#include "tests/server/test_server.h"

namespace motion::test {
namespace {

// A server whose v2 is a tiny steerable model (v1 stays the shipped one, which takes no control).
class ControlServer : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { server_ = new TestServer; }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  void SetUp() override {
    static bool trained = false;
    if (!trained) {
      ASSERT_NO_FATAL_FAILURE(use_tiny_model(server_->root() / "v2", "--control true"));
      trained = true;
    }
  }
  TestServer& t() { return *server_; }
  nlohmann::json manifest() {
    return nlohmann::json::parse(std::ifstream(server_->root() / "v2" / "manifest.json"));
  }
  static TestServer* server_;
};
TestServer* ControlServer::server_ = nullptr;

v1::OpenSession open_v2(uint64_t rng_seed, int64_t max_frames) {
  v1::OpenSession o;
  o.set_model_version("v2");
  o.set_rng_seed(rng_seed);
  o.set_max_frames(max_frames);
  return o;
}

v1::Control turn(double heading_deg, double speed_mps) {
  v1::Control c;
  c.set_heading_deg(heading_deg);
  c.set_speed_mps(speed_mps);
  return c;
}

v1::StreamRequest set_control(const v1::Control& c, int64_t at_frame = -1) {
  v1::StreamRequest r;
  *r.mutable_set_control()->mutable_control() = c;
  if (at_frame >= 0) r.mutable_set_control()->set_at_frame(at_frame);
  return r;
}

// Sends each control to the running stream `s` and expects its INVALID_ARGUMENT event naming the
// field, in order; the session runs on after them and ends when stopped.
void expect_refused_and_running(LiveStream& s, const std::vector<std::pair<v1::Control, std::string>>& cases) {
  for (const auto& [control, why] : cases) s.send(set_control(control));
  ASSERT_TRUE(eventually([&] { return s.errors().size() == cases.size(); }));
  const std::vector<v1::CommandError> errors = s.errors();
  for (size_t i = 0; i < cases.size(); ++i) {
    EXPECT_EQ(errors[i].code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(errors[i].message().find(cases[i].second), std::string::npos) << errors[i].message();
  }
  const int64_t after = s.last_index();
  EXPECT_TRUE(s.wait_index(after + 5)) << "the session stopped after its refused controls";
  v1::StreamRequest stop;
  stop.mutable_stop();
  s.send(stop);
  v1::SessionEnd end;
  EXPECT_TRUE(s.finish(&end).ok());
  EXPECT_EQ(end.reason(), v1::END_REASON_STOPPED);
}

// What the generator gives run alone from that start, the control applied from frame `at` on.
std::vector<std::vector<float>> direct_steered(const Generator& g, const Seed& seed, uint64_t rng, int frames,
                                               int at, const ControlRequest& control) {
  SessionState s = g.start(seed, rng, 1.0f, g.info().default_style, OutputFormat::kChannels);
  std::vector<std::vector<float>> out{g.output(s)}, step;
  for (int f = 1; f < frames; ++f) {
    if (f == at) apply_control(*g.info().control, control, s.control);
    g.step({&s}, step);
    out.push_back(step.at(0));
  }
  return out;
}

// The frame index from which `frames` leave `expected` by more than rounding (-1: never).
int64_t first_difference(const std::vector<v1::Frame>& frames, const std::vector<std::vector<float>>& expected) {
  for (const v1::Frame& f : frames)
    if (max_abs_diff(f, expected.at(static_cast<size_t>(f.index()))) > kChannelTolerance) return f.index();
  return -1;
}

TEST_F(ControlServer, ModelDetailAndHeadersListTheManifestsRanges) {
  auto models = v1::Models::NewStub(t().channel());
  const nlohmann::json control = manifest().at("control");
  for (const char* version : {"v1", "v2"}) {
    grpc::ClientContext ctx;
    v1::GetModelRequest req;
    req.set_version(version);
    v1::ModelDetail detail;
    ASSERT_TRUE(models->Get(&ctx, req, &detail).ok());
    ASSERT_EQ(detail.has_control(), std::string(version) == "v2") << version;
    if (!detail.has_control()) continue;
    const v1::ControlRange& r = detail.control();
    EXPECT_DOUBLE_EQ(r.speed_min_mps(), control.at("speed_range_mps")[0].get<double>());
    EXPECT_DOUBLE_EQ(r.speed_max_mps(), control.at("speed_range_mps")[1].get<double>());
    EXPECT_NEAR(r.max_turn_rate_deg_s(), control.at("max_turn_rad").get<double>() * 180 / M_PI, 1e-9);
    ASSERT_EQ(static_cast<size_t>(r.gaits_size()), control.at("label_speed_mps").size());
    for (const v1::Gait& g : r.gaits())
      EXPECT_DOUBLE_EQ(g.speed_mps(), control.at("label_speed_mps").at(g.name()).get<double>()) << g.name();
    EXPECT_EQ(r.motion_styles_size(), 0);
  }
  // A session opened with a heading starts with it, at its seed label's median speed.
  v1::OpenSession o = open_v2(5, 3);
  o.mutable_control()->set_heading_deg(-90);
  const StreamResult s = run_stream(t().channel(), o);
  ASSERT_TRUE(s.status.ok()) << s.status.error_message();
  ASSERT_TRUE(s.header.has_control_range());
  EXPECT_DOUBLE_EQ(s.header.control().heading_deg(), 270);
  EXPECT_GT(s.header.control().speed_mps(), 0);
}

TEST_F(ControlServer, ControlsAModelCannotTakeAreRefusedByNameAndTheSessionRunsOn) {
  // The shipped model takes no control: the open is refused.
  v1::OpenSession plain;
  plain.set_max_frames(2);
  *plain.mutable_control() = turn(90, 1);
  const StreamResult refused = run_stream(t().channel(), plain);
  EXPECT_EQ(refused.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(refused.status.error_message().find("open.control: model v1 takes no control"), std::string::npos)
      << refused.status.error_message();

  v1::OpenSession o = open_v2(7, 0);
  o.set_fps(60);
  LiveStream s(t().channel(), o);
  ASSERT_TRUE(s.wait_frames(2));
  v1::Control bad_speed, bad_gait, bad_heading, bad_style;
  bad_speed.set_speed_mps(1000);
  bad_gait.set_gait("fly");
  bad_heading.set_heading_deg(std::nan(""));
  bad_style.set_motion_style("elderly");
  const std::vector<std::pair<v1::Control, std::string>> cases = {
      {bad_speed, "set_control.control.speed_mps: 1000 is outside the model's range"},
      {bad_gait, "set_control.control.gait: 'fly' is not a gait of the model"},
      {bad_heading, "set_control.control.heading_deg: must be finite"},
      {bad_style, "set_control.control.motion_style: 'elderly' is not a motion style of the model (it has none)"}};
  expect_refused_and_running(s, cases);
}

TEST_F(ControlServer, AStreamsControlReachesTheNetworkAtItsFrame) {
  const auto direct = load_native_generator((t().root() / "v2").string());
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = direct->info().seed_trials.front();
  seed.frame = 3;
  ControlRequest request;
  request.heading = M_PI / 2;
  request.speed = direct->info().control->speed_max;
  const int frames = 40, at = 15;
  const auto unsteered = direct_steered(*direct, seed, 11, frames, frames, request);
  const auto steered = direct_steered(*direct, seed, 11, frames, at, request);

  v1::OpenSession o = open_v2(11, frames);
  o.mutable_seed()->mutable_dataset()->set_trial(seed.trial);
  o.mutable_seed()->mutable_dataset()->set_frame(seed.frame);
  o.set_fps(30);  // paced, so the command is read long before frame `at` is due
  LiveStream s(t().channel(), o);
  ASSERT_TRUE(s.wait_frames(1));
  s.send(set_control(turn(90, request.speed.value()), at));
  ASSERT_TRUE(s.wait_frames(frames));
  v1::SessionEnd end;
  ASSERT_TRUE(s.finish(&end).ok());
  const std::vector<v1::Frame> got = s.copy();
  ASSERT_EQ(got.size(), static_cast<size_t>(frames));
  EXPECT_EQ(first_difference(got, steered), -1) << "the server's frames are not the steered direct run's";
  EXPECT_EQ(first_difference(got, unsteered), at) << "the control changed frames before its frame, or none";

  // The same script given with the open gives the same frames, however fast they are read.
  v1::OpenSession scripted = o;
  scripted.set_fps(0);
  auto* c = scripted.add_controls();
  c->set_frame(at);
  *c->mutable_control() = turn(90, request.speed.value());
  const StreamResult again = run_stream(t().channel(), scripted);
  ASSERT_TRUE(again.status.ok()) << again.status.error_message();
  EXPECT_EQ(first_difference(again.frames, steered), -1);
  const double latency = sample(http_get(t().metrics_port(), "/metrics"), "motion_control_latency_seconds_count");
  EXPECT_GE(latency, 1);
}

// A path given in the output's axes and unit (here the default: the channels' file unit) steers the
// session as the same path in metres on the model's ground steers the generator; bad waypoints
// are refused by name and the session runs on.
TEST_F(ControlServer, APathInTheOutputsUnitIsTheModelsPathAndBadWaypointsAreRefused) {
  const auto direct = load_native_generator((t().root() / "v2").string());
  const ModelInfo& info = direct->info();
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = info.seed_trials.front();
  seed.frame = 3;
  const SessionState start = direct->start(seed, 13, 1.0f, info.default_style, OutputFormat::kChannels);
  const double unit = info.unit_metres, x = start.position[0] * unit, z = start.position[1] * unit;
  ControlRequest request;  // 3 m to the left, then 3 m back behind the start, at the top speed
  request.path = {{x + 3, z, info.control->speed_max}, {x + 3, z - 3, 0}};
  const int frames = 30, at = 10;
  const auto steered = direct_steered(*direct, seed, 13, frames, at, request);

  v1::OpenSession o = open_v2(13, frames);
  o.mutable_seed()->mutable_dataset()->set_trial(seed.trial);
  o.mutable_seed()->mutable_dataset()->set_frame(seed.frame);
  auto* c = o.add_controls();
  c->set_frame(at);
  for (const Waypoint& w : request.path) {
    v1::Waypoint* p = c->mutable_control()->add_path();
    p->set_x(w.x / unit);
    p->set_y(123);  // the up coordinate is ignored
    p->set_z(w.z / unit);
    if (w.speed > 0) p->set_speed_mps(w.speed);
  }
  const StreamResult got = run_stream(t().channel(), o);
  ASSERT_TRUE(got.status.ok()) << got.status.error_message();
  EXPECT_EQ(first_difference(got.frames, steered), -1) << "the server's path is not the model's";
  const auto unsteered = direct_steered(*direct, seed, 13, frames, frames, request);
  EXPECT_EQ(first_difference(got.frames, unsteered), at);

  v1::OpenSession live = open_v2(7, 0);
  live.set_fps(60);
  LiveStream s(t().channel(), live);
  ASSERT_TRUE(s.wait_frames(2));
  v1::Control too_many, not_finite, too_fast, not_a_speed;
  for (size_t i = 0; i <= kMaxWaypoints; ++i) too_many.add_path()->set_x(static_cast<double>(i));
  not_finite.add_path()->set_z(std::nan(""));
  too_fast.add_path()->set_speed_mps(1000);
  not_a_speed.add_path()->set_speed_mps(-1);
  const std::vector<std::pair<v1::Control, std::string>> cases = {
      {too_many, "set_control.control.path: 257 waypoints, at most 256"},
      {not_finite, "set_control.control.path[0]: the point must be finite"},
      {too_fast, "set_control.control.path[0].speed_mps: 1000 is outside the model's range"},
      {not_a_speed, "set_control.control.path[0].speed_mps: -1.000000 is not a speed > 0"}};
  expect_refused_and_running(s, cases);
}

TEST_F(ControlServer, ASteeredGroupCharacterTurnsWhileItsNeighboursKeepGoing) {
  const auto direct = load_native_generator((t().root() / "v2").string());
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = direct->info().seed_trials.front();
  seed.frame = 1;
  ControlRequest request;
  request.gait = direct->info().control->gait_speed.begin()->first;
  request.heading = -M_PI / 2;
  const int frames = 30, at = 12;
  auto stub = v1::MotionSynthesis::NewStub(t().channel());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto stream = stub->StreamGroup(&ctx);
  v1::GroupRequest req;
  for (uint32_t key = 0; key < 3; ++key) {
    v1::OpenSession o = open_v2(20 + key, frames);
    o.mutable_seed()->mutable_dataset()->set_trial(seed.trial);
    o.mutable_seed()->mutable_dataset()->set_frame(seed.frame);
    o.set_fps(30);
    auto* c = req.add_commands();
    c->set_key(key);
    *c->mutable_command()->mutable_open() = o;
  }
  v1::Control control;
  control.set_gait(request.gait);
  control.set_heading_deg(-90);
  auto* steer = req.add_commands();
  steer->set_key(1);
  *steer->mutable_command() = set_control(control, at);
  ASSERT_TRUE(stream->Write(req));
  std::map<uint32_t, std::vector<v1::Frame>> got;
  int ended = 0;
  v1::GroupResponse msg;
  while (ended < 3 && stream->Read(&msg))
    for (const v1::GroupEvent& e : msg.events()) {
      ASSERT_FALSE(e.has_error()) << e.error().message();
      if (e.has_frame()) got[e.key()].push_back(e.frame());
      if (e.has_end()) ++ended;
    }
  stream->WritesDone();
  ASSERT_TRUE(stream->Finish().ok());
  for (uint32_t key = 0; key < 3; ++key) {
    const auto expected = direct_steered(*direct, seed, 20 + key, frames, key == 1 ? at : frames, request);
    ASSERT_EQ(got[key].size(), static_cast<size_t>(frames)) << key;
    EXPECT_EQ(first_difference(got[key], expected), -1) << "key " << key;
  }
  const auto unsteered = direct_steered(*direct, seed, 21, frames, frames, request);
  EXPECT_EQ(first_difference(got[1], unsteered), at);
}

TEST_F(ControlServer, GenerateAppliesItsControlsAtTheirFramesAndRefusesBadOnes) {
  const auto direct = load_native_generator((t().root() / "v2").string());
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = direct->info().seed_trials.front();
  seed.frame = 2;
  const int frames = 25, at = 9;
  ControlRequest request;
  request.heading = M_PI;
  auto stub = v1::MotionSynthesis::NewStub(t().channel());
  auto call = [&](const v1::GenerateRequest& req, std::vector<v1::Sequence>& out) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    auto reader = stub->Generate(&ctx, req);
    v1::GenerateResponse msg;
    while (reader->Read(&msg))
      if (msg.has_sequence()) out.push_back(msg.sequence());
    return reader->Finish();
  };
  v1::GenerateRequest req;
  req.set_model_version("v2");
  req.mutable_seed()->mutable_dataset()->set_trial(seed.trial);
  req.mutable_seed()->mutable_dataset()->set_frame(seed.frame);
  req.set_rng_seed(31);
  req.set_count(2);
  req.set_frames(frames);
  auto* c = req.add_controls();
  c->set_frame(at);
  c->mutable_control()->set_heading_deg(180);
  std::vector<v1::Sequence> sequences;
  ASSERT_TRUE(call(req, sequences).ok());
  ASSERT_EQ(sequences.size(), 2u);
  const size_t C = direct->info().channel_names.size();
  for (const v1::Sequence& q : sequences) {
    const auto expected = direct_steered(*direct, seed, 31 + q.index(), frames, at, request);
    std::vector<v1::Frame> split(frames);
    for (int f = 0; f < frames; ++f) {
      split[f].set_index(f);
      split[f].mutable_values()->Assign(q.values().begin() + f * C, q.values().begin() + (f + 1) * C);
    }
    EXPECT_EQ(first_difference(split, expected), -1) << "sequence " << q.index();
  }
  // Out of order, past the end, an unknown gait: each refused by its path.
  const std::vector<std::pair<std::function<void(v1::GenerateRequest&)>, std::string>> bad = {
      {[](v1::GenerateRequest& r) { r.add_controls()->set_frame(3); }, "controls[1].frame: 3 comes before"},
      {[&](v1::GenerateRequest& r) { r.mutable_controls(0)->set_frame(frames); }, "controls[0].frame: 25 is outside"},
      {[](v1::GenerateRequest& r) { r.mutable_controls(0)->mutable_control()->set_gait("crawl"); },
       "controls[0].control.gait: 'crawl'"}};
  for (const auto& [edit, why] : bad) {
    v1::GenerateRequest b = req;
    edit(b);
    std::vector<v1::Sequence> none;
    const grpc::Status status = call(b, none);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << why;
    EXPECT_NE(status.error_message().find(why), std::string::npos) << status.error_message();
  }
}

TEST_F(ControlServer, MotionctlsControlScriptReproducesItsBvhAndNamesABadLine) {
  const std::string seed = load_native_generator((t().root() / "v2").string())->info().seed_trials.front();
  const std::filesystem::path dir = temp_path("motionctl_control");
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "joystick.txt") << "# seconds, then field=value\n0 heading=45\n0.5 heading=200 gait=walk\n"
                                         "1 speed=1.0  # faster\n";
  auto stream_to = [&](const std::string& out, const std::string& extra) {
    std::string log;
    const int rc = run_tool(MOTION_BINARY_DIR "/client/motionctl --server " + t().address(),
                            "stream --model v2 --seed " + seed + ":2 --rng-seed 9 --frames 60 --out " +
                                (dir / out).string() + " " + extra,
                            log);
    EXPECT_EQ(rc, 0) << log;
    std::ifstream in(dir / out);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string script = "--control-script " + (dir / "joystick.txt").string();
  const std::string a = stream_to("a.bvh", script), b = stream_to("b.bvh", script), plain = stream_to("c.bvh", "");
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b) << "the same seed and script gave two different BVH files";
  EXPECT_NE(a, plain) << "the script changed nothing";

  std::ofstream(dir / "bad.txt") << "0 heading=10\n2 heading=fast\n";
  std::string log;
  EXPECT_EQ(run_tool(MOTION_BINARY_DIR "/client/motionctl --server " + t().address(),
                     "stream --model v2 --frames 5 --control-script " + (dir / "bad.txt").string(), log),
            2);
  EXPECT_NE(log.find("bad.txt:2: heading=fast is not a finite number"), std::string::npos) << log;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace motion::test
