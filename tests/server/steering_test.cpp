// Steering a live session: pause, resume, reseed, noise scale, stop; and steering after the end.
#include <gtest/gtest.h>

#include <condition_variable>
#include <mutex>
#include <thread>

#include "tests/server/test_server.h"

namespace motion::test {
namespace {

// A stream whose frames a background thread collects.
class LiveStream {
 public:
  LiveStream(const std::shared_ptr<grpc::Channel>& channel, const v1::OpenSession& open)
      : stub_(v1::MotionSynthesis::NewStub(channel)), stream_(stub_->Stream(&ctx_)) {
    stream_->Write(open_request(open));
    reader_ = std::thread([this] {
      v1::StreamResponse msg;
      while (stream_->Read(&msg)) {
        std::lock_guard<std::mutex> lock(mu_);
        if (msg.has_header()) header_ = msg.header();
        if (msg.has_frame()) frames_.push_back(msg.frame());
        if (msg.has_end()) end_ = msg.end();
        cv_.notify_all();
      }
    });
  }
  ~LiveStream() {
    if (reader_.joinable()) {
      ctx_.TryCancel();
      reader_.join();
    }
  }
  void send(const v1::StreamRequest& r) { stream_->Write(r); }
  size_t frames() {
    std::lock_guard<std::mutex> lock(mu_);
    return frames_.size();
  }
  bool wait_frames(size_t n, double seconds = 10) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return frames_.size() >= n; });
  }
  std::vector<v1::Frame> copy() {
    std::lock_guard<std::mutex> lock(mu_);
    return frames_;
  }
  v1::SessionHeader header() {
    std::lock_guard<std::mutex> lock(mu_);
    return header_;
  }
  grpc::Status finish(v1::SessionEnd* end) {
    stream_->WritesDone();
    reader_.join();
    if (end) *end = end_;
    return stream_->Finish();
  }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<v1::MotionSynthesis::Stub> stub_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::StreamRequest, v1::StreamResponse>> stream_;
  std::thread reader_;
  std::mutex mu_;
  std::condition_variable cv_;
  v1::SessionHeader header_;
  std::vector<v1::Frame> frames_;
  v1::SessionEnd end_;
};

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

TEST(Steering, PauseStopsFramesAndResumeContinuesWithoutGaps) {
  TestServer t;
  v1::OpenSession open;
  open.set_fps(100);
  LiveStream s(t.channel(), open);
  ASSERT_TRUE(s.wait_frames(5));
  s.send(pause());
  std::this_thread::sleep_for(std::chrono::milliseconds(150));  // frames already under way land
  const size_t paused_at = s.frames();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(s.frames(), paused_at);  // 30 frames would have come at 100 fps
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
}

TEST(Steering, ReseedAndNoiseScaleRestartFromTheNewSeed) {
  TestServer t;
  auto model = t.server().registry().get("v1");
  const ModelInfo& info = model->info();
  ASSERT_FALSE(info.seed_trials.empty());
  v1::OpenSession open;
  open.set_fps(100);
  open.set_rng_seed(5);
  LiveStream s(t.channel(), open);
  ASSERT_TRUE(s.wait_frames(3));
  s.send(pause());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const size_t before = s.frames();

  v1::StreamRequest noise;
  noise.mutable_set_noise_scale()->set_noise_scale(0.25f);
  s.send(noise);
  v1::StreamRequest reseed;
  reseed.mutable_reseed()->mutable_seed()->mutable_dataset()->set_trial(info.seed_trials[0]);
  reseed.mutable_reseed()->mutable_seed()->mutable_dataset()->set_frame(1);
  reseed.mutable_reseed()->set_rng_seed(77);
  s.send(reseed);
  s.send(resume());
  ASSERT_TRUE(s.wait_frames(before + 10));
  s.send(stop());
  ASSERT_TRUE(s.finish(nullptr).ok());

  const auto frames = s.copy();
  Seed seed;
  seed.kind = Seed::Kind::kDataset;
  seed.trial = info.seed_trials[0];
  seed.frame = 1;
  const StyleMode style =
      s.header().style() == v1::STYLE_MODE_ONES ? StyleMode::kOnes : StyleMode::kCurrent;
  auto direct = load_generator(default_model_dir(), 1);
  const auto expected = direct_frames(*direct, seed, 77, 0.25f, style, OutputFormat::kChannels, 10);
  // Indices continue across the pause; a paced frame a loaded machine dropped is counted, and
  // the frames that did arrive are the direct run's at their index.
  const int64_t next = frames[before - 1].index() + 1;
  int compared = 0;
  for (size_t i = before; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].index(), static_cast<int64_t>(i) + frames[i].dropped_frames()) << i;
    const int64_t k = frames[i].index() - next;
    if (k < 0 || k >= 10) continue;
    EXPECT_LT(max_abs_diff(frames[i], expected[k]), 1e-2) << "frame " << k;
    ++compared;
  }
  EXPECT_GT(compared, 0);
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
