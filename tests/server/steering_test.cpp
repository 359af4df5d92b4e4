// Steering a live session: pause, resume, reseed, noise scale, stop; and steering after the end.
#include <gtest/gtest.h>

#include "server/transport/stream_call.h"
#include "tests/server/test_server.h"

namespace motion::test {
namespace {

v1::StreamRequest pause() {
  v1::StreamRequest r;
  r.mutable_pause();
  return r;
}
v1::StreamRequest resume() {
  v1::StreamRequest r;
  r.mutable_resume();
  return r;
}
v1::StreamRequest stop() {
  v1::StreamRequest r;
  r.mutable_stop();
  return r;
}

std::shared_ptr<server::LiveSession> call_of(TestServer& t, LiveStream& s) {
  const auto call = t.server().sessions().find(s.header().session_id());
  EXPECT_TRUE(call) << "no live session " << s.header().session_id();
  return call;
}

Seed dataset_seed(const ModelInfo& info) {
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = info.seed_trials.at(0);
  seed.frame = 1;
  return seed;
}

v1::StreamRequest reseed_request(const Seed& seed, uint64_t rng_seed) {
  v1::StreamRequest r;
  r.mutable_reseed()->mutable_seed()->mutable_dataset()->set_trial(seed.trial);
  r.mutable_reseed()->mutable_seed()->mutable_dataset()->set_frame(seed.frame);
  r.mutable_reseed()->set_rng_seed(rng_seed);
  return r;
}

// The first frame at or after `from` that is `pose`; -1 if none.
int64_t find_frame(const std::vector<v1::Frame>& frames, const std::vector<float>& pose, size_t from) {
  for (size_t i = from; i < frames.size(); ++i)
    if (max_abs_diff(frames[i], pose) < kChannelTolerance) return static_cast<int64_t>(i);
  return -1;
}

double seconds_of(const google::protobuf::Timestamp& ts) { return ts.seconds() + ts.nanos() * 1e-9; }

// No sleeps: a second session at the same fps shares the paused one's ticks, so its frame
// indices are the server's clock.
TEST(Steering, PauseStopsFramesAndResumeRestartsTheTimeline) {
  TestServer t;
  v1::OpenSession open;
  open.set_fps(100);
  LiveStream s(t.channel(), open);
  LiveStream clock(t.channel(), open);
  ASSERT_TRUE(s.wait_frames(5));
  ASSERT_TRUE(clock.wait_frames(1));
  const auto call = call_of(t, s);
  ASSERT_TRUE(call);
  s.send(pause());
  ASSERT_TRUE(eventually([&] { return call->stats().paused; }));
  // A step that started before the pause is done once the clock has a frame of a later step
  // (at most one is being written and one waits behind it, per session); then everything the
  // paused session produced reaches the client.
  ASSERT_TRUE(clock.wait_index(clock.last_index() + 4));
  ASSERT_TRUE(eventually([&] {
    const auto st = call->stats();
    return st.buffered_frames == 0 && s.frames() == static_cast<size_t>(st.frames_sent);
  }));
  const size_t paused_at = s.frames();
  ASSERT_TRUE(clock.wait_index(clock.last_index() + 30));  // 30 ticks of the shared timeline
  EXPECT_EQ(s.frames(), paused_at);
  EXPECT_EQ(call->stats().frames_sent, static_cast<int64_t>(paused_at));

  const double resumed_at = std::chrono::duration<double>(
      std::chrono::system_clock::now().time_since_epoch()).count();
  s.send(resume());
  ASSERT_TRUE(s.wait_frames(paused_at + 5));
  s.send(stop());
  v1::SessionEnd end;
  ASSERT_TRUE(s.finish(&end).ok());
  EXPECT_EQ(end.reason(), v1::END_REASON_STOPPED);
  const auto frames = s.copy();
  // The pause skips no index. A loaded machine may still drop a paced frame that went stale
  // behind the one in flight; each frame counts the drops before it, so every index is accounted.
  for (size_t i = 0; i < frames.size(); ++i)
    EXPECT_EQ(frames[i].index(), static_cast<int64_t>(i) + frames[i].dropped_frames()) << i;
  EXPECT_EQ(end.frames(), static_cast<int64_t>(frames.size()));
  // The timeline restarts at the resume instead of being due in the past (and bursting); 1 ms
  // for the server's steady-to-wall clock conversion.
  EXPECT_GE(seconds_of(frames[paused_at].due_time()), resumed_at - 1e-3);
  for (size_t i = paused_at + 1; i < frames.size(); ++i)
    EXPECT_NEAR(seconds_of(frames[i].due_time()) - seconds_of(frames[i - 1].due_time()),
                (frames[i].index() - frames[i - 1].index()) / 100.0, 1e-3) << i;
}

// Unpaced, so nothing is dropped and every frame after the reseed is compared.
TEST(Steering, ReseedAndNoiseScaleRestartFromTheNewSeed) {
  TestServer t;
  const ModelInfo& info = t.server().registry().get("v1")->info();
  v1::OpenSession open;
  open.set_rng_seed(5);
  LiveStream s(t.channel(), open);
  ASSERT_TRUE(s.wait_frames(3));
  const auto call = call_of(t, s);
  ASSERT_TRUE(call);
  s.send(pause());
  ASSERT_TRUE(eventually([&] { return call->stats().paused; }));
  // What the server had produced when the pause reached it (the client may not have read it all
  // yet on a loaded machine).
  const auto paused = call->stats();
  const size_t before = static_cast<size_t>(paused.frames_sent + paused.buffered_frames);
  v1::StreamRequest noise;
  noise.mutable_set_noise_scale()->set_noise_scale(0.25f);
  s.send(noise);
  const Seed seed = dataset_seed(info);
  s.send(reseed_request(seed, 77));
  s.send(resume());
  constexpr int kCompared = 10;
  ASSERT_TRUE(s.wait_frames(before + 2 + kCompared));
  s.send(stop());
  ASSERT_TRUE(s.finish(nullptr).ok());

  const auto frames = s.copy();
  auto direct = load_native_generator(default_model_dir());
  const auto expected = direct_frames(*direct, seed, 77, 0.25f, from_proto(s.header().style()),
                                      OutputFormat::kChannels, kCompared);
  const int64_t k0 = find_frame(frames, expected[0], 1);
  ASSERT_GE(k0, 1) << "no frame is the new seed pose";
  // Paused, the session produced at most the frame being written and one step under way.
  EXPECT_LE(k0, static_cast<int64_t>(before + 2));
  ASSERT_GE(frames.size(), static_cast<size_t>(k0 + kCompared));
  for (int k = 0; k < kCompared; ++k) {
    EXPECT_EQ(frames[k0 + k].index(), k0 + k);  // indices continue
    EXPECT_LT(max_abs_diff(frames[k0 + k], expected[k]), kChannelTolerance) << "frame " << k;
  }
}

// rng_seed 0 in a reseed keeps the session's noise sequence: the frames after the new seed pose
// are what the seed state gives with the rng the session had reached.
TEST(Steering, ReseedWithRngSeedZeroKeepsTheNoiseSequence) {
  TestServer t;
  const ModelInfo& info = t.server().registry().get("v1")->info();
  v1::OpenSession open;
  open.set_rng_seed(5);
  open.set_noise_scale(4);  // noise that shows: the check below must tell two sequences apart
  LiveStream s(t.channel(), open);
  ASSERT_TRUE(s.wait_frames(3));
  const Seed seed = dataset_seed(info);
  s.send(reseed_request(seed, 0));
  auto direct = load_native_generator(default_model_dir());
  const StyleMode style = from_proto(s.header().style());
  const std::vector<float> seed_pose = direct->output(
      direct->start(seed, 1, 1.0f, style, OutputFormat::kChannels));
  constexpr int kCompared = 20;
  int64_t k0 = -1;
  ASSERT_TRUE(eventually([&] {
    const auto frames = s.copy();
    k0 = find_frame(frames, seed_pose, 1);
    return k0 > 0 && frames.size() >= static_cast<size_t>(k0 + kCompared);
  }));
  s.send(stop());
  ASSERT_TRUE(s.finish(nullptr).ok());
  const auto frames = s.copy();

  // The session's own run up to the reseed: frame 0 is its seed pose, then k0 - 1 steps.
  SessionState old_state = direct->start(Seed{}, 5, 4.0f, style, OutputFormat::kChannels);
  std::vector<std::vector<float>> out;
  for (int64_t i = 1; i < k0; ++i) direct->step({&old_state}, out);
  SessionState kept = direct->start(seed, 1, 1.0f, style, OutputFormat::kChannels);
  kept.rng = old_state.rng;
  kept.noise_scale = old_state.noise_scale;
  SessionState fresh = kept;
  fresh.rng.seed(1);
  const auto expected = direct_frames(*direct, kept, kCompared);
  const auto restarted = direct_frames(*direct, fresh, kCompared);
  double apart = 0;
  for (int k = 0; k < kCompared; ++k) {
    EXPECT_LT(max_abs_diff(frames[k0 + k], expected[k]), kChannelTolerance) << "frame " << k;
    apart = std::max(apart, max_abs_diff(frames[k0 + k], restarted[k]));
  }
  // The check can tell: a restarted noise sequence gives other frames.
  std::cout << "a restarted noise sequence differs by up to " << apart << "\n";
  EXPECT_GT(apart, 10 * kChannelTolerance);
}

TEST(Steering, SteeringAfterTheEndIsFailedPrecondition) {
  TestServer t;
  v1::OpenSession open;
  open.set_max_frames(3);
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  grpc::ClientContext ctx;
  auto stream = stub->Stream(&ctx);
  stream->Write(open_request(open));
  v1::StreamResponse msg;
  bool ended = false;
  while (!ended && stream->Read(&msg)) ended = msg.has_end();
  ASSERT_TRUE(ended);
  EXPECT_EQ(msg.end().reason(), v1::END_REASON_MAX_FRAMES);
  stream->Write(pause());
  while (stream->Read(&msg)) {
  }
  const grpc::Status status = stream->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << status.error_message();
  EXPECT_NE(status.error_message().find("ended"), std::string::npos) << status.error_message();
}

}  // namespace
}  // namespace motion::test
