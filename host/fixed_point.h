// The rigid bodies' reaction sums on the host: 64-bit two's-complement
// fixed-point integers stored as word pairs, low word first (see
// hs_fixed_add), so sums are exact and their order does not matter.
#pragma once

#include <span>

namespace hetsim {

// Adds fixed-point sums word pair by word pair.
void add_fixed_sums(std::span<unsigned int> into, std::span<const unsigned int> from);
// One fixed-point sum as a double: sum / scale.
double fixed_value(const unsigned int* words, float scale);

}  // namespace hetsim
