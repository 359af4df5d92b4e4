#pragma once
// One MotionSynthesis.Generate call: `count` scheduler sessions (unpaced, not flow-controlled)
// that share the batched step with live streams; each finished sequence is written at once.
#include <grpcpp/grpcpp.h>

#include <memory>
#include <vector>

#include "motion/v1/motion.grpc.pb.h"
#include "server/engine/scheduler.h"
#include "server/transport/requests.h"
#include "server/transport/runtime.h"
#include "server/transport/write_queue.h"

namespace motion::server {

// What waits in a Generate's write queue: the header, finished sequences.
struct GenerateItem {
  v1::GenerateResponse message;
};

class GenerateCall : public WriteQueue<grpc::ServerWriteReactor<v1::GenerateResponse>, GenerateItem>,
                     public std::enable_shared_from_this<GenerateCall> {
 public:
  static GenerateCall* create(Runtime& rt, grpc::CallbackServerContext* ctx,
                              const v1::GenerateRequest* request);
  GenerateCall(Runtime& rt, grpc::CallbackServerContext* ctx);

  void on_frame(int sequence, const GeneratedFrame& frame);
  void on_end(int sequence, bool error, const std::string& message);

 private:
  void start(const v1::GenerateRequest& request);  // throws on a bad request
  void queue_header(const GenerateParams& p);
  // A finished sequence's message: its values, root motion and files.
  GenerateItem sequence_item(int sequence, std::vector<float> values,
                             std::vector<RootMotion> root_motion) const;
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;
  // WriteQueue: done once every sequence is queued.
  bool complete_locked() const override { return remaining_ == 0; }
  void on_finish(const grpc::Status& status) override;
  void finish(const grpc::Status& status);
  void remove_sessions();

  Runtime& rt_;
  grpc::CallbackServerContext* ctx_;
  std::shared_ptr<GenerateCall> self_;  // released in OnDone
  std::shared_ptr<LoadedModel> model_;
  std::vector<std::shared_ptr<FrameSink>> sinks_;
  std::vector<std::shared_ptr<Session>> sessions_;
  Skeleton skeleton_;  // the sequences' skeleton: the model's, or in the output space's axes and unit

  // Under mu_ (WriteQueue's):
  std::vector<std::vector<float>> buffers_;
  std::vector<std::vector<RootMotion>> root_motion_;  // in-place sequences: one per frame
  uint64_t rng_seed_ = 0;
  int frames_ = 0;
  bool bvh_ = false;
  bool glb_ = false;
  std::vector<DataSource> data_sources_;  // the glb's licence: the model's data
  int remaining_ = 0;
};

}  // namespace motion::server
