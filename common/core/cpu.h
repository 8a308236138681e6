#pragma once
// What the CPU running the process offers, for the code that has an AVX2 build beside its baseline one (the
// estimator's lanes, the blur). Both builds give the same bits; AVX2 only decides the speed.
namespace rsmref {

inline bool cpuHasAvx2() {
  static const bool avx2 = __builtin_cpu_supports("avx2");
  return avx2;
}

}  // namespace rsmref
