// SplitMix64, shared by the degradations (extremis.cpp) and the repeat generator (derive.cpp): tiny, fast, well
// mixed, and defined bit-for-bit, so noise patterns are reproducible on every platform (std:: distributions are not).
#pragma once

#include <cstdint>

namespace dichflow::extremis::detail {

struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
};

}  // namespace dichflow::extremis::detail
