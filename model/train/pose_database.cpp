#include "model/train/pose_database.h"

#include <algorithm>

#include <torch/torch.h>

#include "model/data/error.h"
#include "model/runtime/native_weights.h"

namespace motion {

PoseDatabase build_pose_database(const Dataset& dataset, const FilterConfig& filters) {
  PoseDatabase db;
  const Normalizer& z = dataset.normalizer;
  const int D = dataset.layout.dim();
  for (int d = 0; d < D; ++d)
    if (!z.constant[d] && (d < FeatureLayout::kPathBegin || d >= FeatureLayout::kPathBegin + FeatureLayout::kPathSize))
      db.channels.push_back(d);
  const int64_t M = db.channels.size();
  const float w = static_cast<float>(filters.velocity_weight);
  std::vector<float> keys;
  int clip_number = 0;
  for (const FeatureClip& clip : dataset.train) {
    if (clip.phase != 0) continue;
    ++clip_number;
    std::vector<float> v(clip.values);
    z.normalize(v);
    for (int t = 1; t + 1 < clip.frames; t += filters.projection_stride) {
      const float *x = v.data() + int64_t(t) * D, *p = x - D, *n = x + D;
      for (int c : db.channels) db.poses.push_back(x[c]);
      for (int c : db.channels) db.next.push_back(n[c]);
      for (int c : db.channels) keys.push_back(x[c]);
      for (int c : db.channels) keys.push_back(w * (x[c] - p[c]));
      db.clip.push_back(clip_number);
    }
  }
  const int64_t N = db.poses.size() / std::max<int64_t>(M, 1);
  const int64_t K = std::min<int64_t>(filters.projection_rank, 2 * M);
  if (N < 2 || M < 1) throw InvalidArgument("pose database: the train split has fewer than two frames to project onto");
  torch::NoGradGuard no_grad;
  const auto X = torch::from_blob(keys.data(), {N, 2 * M}).to(torch::kDouble);
  const auto mean = X.mean(0);
  const auto centred = X - mean;
  // Eigenvectors of the covariance in ascending order of eigenvalue: the last K span the key best.
  const auto [values, vectors] = torch::linalg_eigh(centred.t().mm(centred) / double(N));
  const auto basis = vectors.narrow(1, 2 * M - K, K).flip(1).t().contiguous();  // (K, 2M)
  const auto projected = centred.mm(basis.t()).to(torch::kFloat).contiguous();
  const auto mean_f = mean.to(torch::kFloat).contiguous(), basis_f = basis.to(torch::kFloat).contiguous();
  db.mean.assign(mean_f.data_ptr<float>(), mean_f.data_ptr<float>() + 2 * M);
  db.basis.assign(basis_f.data_ptr<float>(), basis_f.data_ptr<float>() + K * 2 * M);
  db.keys.assign(projected.data_ptr<float>(), projected.data_ptr<float>() + N * K);
  // Keys are stored centred, so the query subtracts the mean before it projects.
  return db;
}

std::string pose_database_bytes(const PoseDatabase& db) { return encode_native_weights(encode_pose_database(db)); }

nlohmann::json pose_database_entry(const std::string& bytes, const PoseDatabase& db) {
  return {{"file", kPoseDatabaseFile}, {"crc32", crc32_hex(crc32_of(bytes))}, {"bytes", bytes.size()},
          {"frames", db.frames()},     {"channels", db.channels.size()},      {"rank", db.rank()}};
}

}  // namespace motion
