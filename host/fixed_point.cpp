#include "host/fixed_point.h"

#include <algorithm>
#include <cstdint>

namespace hetsim {

void add_fixed_sums(std::span<unsigned int> into, std::span<const unsigned int> from) {
  for (std::size_t k = 0; k + 1 < std::min(into.size(), from.size()); k += 2) {
    const std::uint64_t a = std::uint64_t(into[k]) | (std::uint64_t(into[k + 1]) << 32);
    const std::uint64_t b = std::uint64_t(from[k]) | (std::uint64_t(from[k + 1]) << 32);
    const std::uint64_t sum = a + b;  // modulo 2^64: two's-complement addition
    into[k] = unsigned(sum);
    into[k + 1] = unsigned(sum >> 32);
  }
}

double fixed_value(const unsigned int* words, float scale) {
  const std::uint64_t bits = std::uint64_t(words[0]) | (std::uint64_t(words[1]) << 32);
  return double(std::int64_t(bits)) / double(scale);
}

}  // namespace hetsim
