// A hint that a cache line will be read soon, for the pool's gathers that
// visit memory out of order (no result depends on it).
#pragma once

namespace hetsim {

// On x86 an asm statement: GCC 12 dropped every __builtin_prefetch of the
// small gather, without a word, once its rows' extent came from the rows'
// lengths (none was left in the binary, and the settled wave machine's
// gather took 1.5x as long); an asm volatile is never dropped. Check with
// `objdump -d build/hetsim | grep -c prefetcht0`.
inline void prefetch_line(const void* p) {
#if defined(__x86_64__) || defined(__i386__)
  asm volatile("prefetcht0 %0" : : "m"(*static_cast<const char*>(p)));
#else
  __builtin_prefetch(p);
#endif
}

}  // namespace hetsim
