// A native generator step allocates nothing once its sessions and outputs exist, in every output
// format: the global operator new is replaced by one that counts while `counting` is set.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <functional>
#include <new>

#include "model/runtime/native_generator.h"
#include "model/runtime/native_net.h"

namespace {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
}  // namespace

// GCC cannot see that this operator new is malloc, so it flags the free in delete.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t size) {
  if (counting) ++allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace motion {
namespace {

const std::string kModel = std::string(MOTION_SOURCE_DIR) + "/models/default";

long allocations_during(const std::function<void()>& f) {
  allocations = 0;
  counting = true;
  f();
  counting = false;
  return allocations;
}

TEST(NativeAllocation, CounterSeesAllocations) {
  EXPECT_GT(allocations_during([] { delete new std::vector<float>(100); }), 0);
}

// In every output format, with the shipped model's filters and foot lock on.
TEST(NativeAllocation, StepAllocatesNothingAfterWarmUp) {
  const auto g = load_native_generator(kModel);
  for (OutputFormat format : {OutputFormat::kFeatures, OutputFormat::kChannels, OutputFormat::kPositions})
    for (int batch : {1, 16, 256}) {
      std::vector<SessionState> states;
      for (int i = 0; i < batch; ++i)
        states.push_back(g->start(Seed{}, i, 1.0f, i % 2 ? StyleMode::kOnes : StyleMode::kCurrent, format));
      std::vector<SessionState*> pointers;
      for (auto& s : states) pointers.push_back(&s);
      std::vector<std::vector<float>> out;
      g->step(pointers, out);  // warm-up: sizes the caller's output vectors and the thread's buffers
      EXPECT_EQ(allocations_during([&] {
                  for (int i = 0; i < 10; ++i) g->step(pointers, out);
                }), 0) << "batch " << batch << ", format " << static_cast<int>(format);
    }
}

}  // namespace
}  // namespace motion
