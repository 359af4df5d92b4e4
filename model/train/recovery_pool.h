#pragma once
// Recovery training (docs/MODEL.md, "Training"): a ring of the model's own rollout end states
// (x_t, x_t-1), and the training starts to find, for a pooled state, the real clip nearest to it.
#include <cstdint>
#include <random>
#include <vector>

#include <torch/torch.h>

#include "model/data/features.h"
#include "model/train/train_config.h"

namespace motion {

// Per feature: whether the match reads it. `modelled` marks the features the network models
// (constant ones never are); RecoveryMatch::kBody also leaves out the root's path.
std::vector<bool> recovery_key(const std::vector<bool>& modelled, RecoveryMatch match);

struct PooledStates {
  torch::Tensor cur, prev;        // (n, D) states drawn from the pool
  std::vector<int64_t> nearest;   // per state, the index of its nearest training start
  double distance = 0;            // mean masked squared distance per matched feature
};

class RecoveryPool {
 public:
  // key: recovery_key(); start_cur, start_prev: (N, D) x_t and x_t-1 of every training start.
  RecoveryPool(int capacity, const std::vector<bool>& key, const torch::Tensor& start_cur,
               const torch::Tensor& start_prev);

  int64_t size() const { return size_; }
  bool full() const { return size_ == cur_.size(0); }
  // n states drawn uniformly with `sampler`, each with the training start nearest to it.
  PooledStates draw(int n, std::mt19937_64& sampler) const;
  // Adds states to the ring, overwriting the oldest once it is full.
  void add(const torch::Tensor& cur, const torch::Tensor& prev);

  // Trainer state, saved in checkpoints.
  const torch::Tensor& cur() const { return cur_; }
  const torch::Tensor& prev() const { return prev_; }
  int64_t next() const { return next_; }
  // Restores a saved pool; false (and unchanged) when its shape is not this pool's.
  bool restore(const torch::Tensor& cur, const torch::Tensor& prev, int64_t size, int64_t next);

 private:
  torch::Tensor cur_, prev_;                  // (capacity, D)
  torch::Tensor key_mask_, start_keys_, start_key_norms_;
  int64_t size_ = 0, next_ = 0;
};

}  // namespace motion
