#pragma once
// What this CPU can run, asked once per process: the AVX-512 kernels of model/data (Euler angles)
// and model/runtime (the engine's products) check the same answer.
namespace motion {

inline bool cpu_has_avx512() {
  static const bool yes = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") != 0;
  }();
  return yes;
}

}  // namespace motion
