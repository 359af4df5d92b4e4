#pragma once
// The projector's exact nearest-neighbour search over the pose database (after Learned Motion
// Matching's bounding-box search). A query is projected onto the database's PCA basis; the
// frames are sorted into blocks of 64 by recursive median splits along the dimension of widest
// spread, and each block keeps its bounding box, so a query skips every block whose box is
// farther than the best frame found so far.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace motion {

class PoseSearch {
 public:
  static constexpr size_t kBlock = 64;

  PoseSearch() = default;
  // `basis`: K x I row-major (K directions over the I key values); `keys`: N x K row-major, each
  // frame's key in that basis.
  PoseSearch(const std::vector<float>& basis, const std::vector<float>& keys, size_t K);
  // The frame whose projected key is nearest (squared distance) to the projection of `key`
  // (I values), the lowest index among equals: what projecting and then scanning every frame
  // in order with plain loops finds. Allocation-free after the first call on a thread.
  size_t nearest(const float* key) const;

 private:
  size_t K_ = 0, I_ = 0, rows_ = 0;  // rows_: K rounded up to 32, the projection's width
  size_t blocks_ = 0, box_blocks_ = 0;  // box_blocks_: blocks rounded up to 8
  std::vector<float> basis_;      // input-major, I x rows_ (zero rows beyond K)
  std::vector<float> keys_;       // block by block, dimension-major inside a block: K x 64 each
  std::vector<uint32_t> frame_;   // database frame of each slot (padding: UINT32_MAX)
  std::vector<float> low_, high_; // the blocks' boxes, dimension-major: K x box_blocks_
};

}  // namespace motion
