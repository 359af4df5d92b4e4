#include "model/train/recovery_pool.h"

#include <algorithm>

namespace motion {

std::vector<bool> recovery_key(const std::vector<bool>& modelled, RecoveryMatch match) {
  std::vector<bool> key(modelled);
  if (match == RecoveryMatch::kBody) {
    const auto path = key.begin() + FeatureLayout::kPathBegin;
    std::fill(path, path + FeatureLayout::kPathSize, false);
  }
  return key;
}

RecoveryPool::RecoveryPool(int capacity, const std::vector<bool>& key, const torch::Tensor& start_cur,
                           const torch::Tensor& start_prev) {
  std::vector<float> key_values(key.begin(), key.end());
  const auto mask = torch::tensor(key_values);
  key_mask_ = torch::cat({mask, mask});
  start_keys_ = torch::cat({start_cur, start_prev}, 1) * key_mask_;
  start_key_norms_ = start_keys_.pow(2).sum(1);
  cur_ = torch::zeros({capacity, start_cur.size(1)});
  prev_ = torch::zeros_like(cur_);
}

PooledStates RecoveryPool::draw(int n, std::mt19937_64& sampler) const {
  std::uniform_int_distribution<int64_t> from_pool(0, size_ - 1);
  std::vector<int64_t> rows(n);
  for (auto& r : rows) r = from_pool(sampler);
  const auto row_index = torch::tensor(rows, torch::kLong);
  PooledStates s;
  s.cur = cur_.index_select(0, row_index);
  s.prev = prev_.index_select(0, row_index);
  const auto query = torch::cat({s.cur, s.prev}, 1) * key_mask_;
  // |q - k|^2 = |q|^2 - 2 q.k + |k|^2; |q|^2 does not change the argmin.
  const auto [best, where] = (start_key_norms_ - 2 * torch::mm(query, start_keys_.t())).min(1);
  s.distance = ((best + query.pow(2).sum(1)).mean() / key_mask_.sum()).item<double>();
  s.nearest.assign(where.data_ptr<int64_t>(), where.data_ptr<int64_t>() + where.size(0));
  return s;
}

void RecoveryPool::add(const torch::Tensor& cur, const torch::Tensor& prev) {
  const int64_t n = cur.size(0), capacity = cur_.size(0);
  auto slots = (torch::arange(n, torch::kLong) + next_) % capacity;
  cur_.index_copy_(0, slots, cur);
  prev_.index_copy_(0, slots, prev);
  next_ = (next_ + n) % capacity;
  size_ = std::min(capacity, size_ + n);
}

bool RecoveryPool::restore(const torch::Tensor& cur, const torch::Tensor& prev, int64_t size,
                           int64_t next) {
  if (cur.sizes() != cur_.sizes() || prev.sizes() != prev_.sizes()) return false;
  cur_ = cur;
  prev_ = prev;
  size_ = size;
  next_ = next;
  return true;
}

}  // namespace motion
