// The one dispatch point for parallel work on the CPU. Two back ends:
//   - oneTBB (the default);
//   - std::thread (build with -DHETSIM_PARALLEL_STD_THREADS=ON), whose
//     synchronisation ThreadSanitizer sees; the race-check build uses it,
//     since the distribution's libtbb is not instrumented.
// Every body depends only on its own range, and reductions combine in a
// fixed order, so results never depend on the back end or thread count.
#pragma once

#include <algorithm>
#include <cstddef>
#include <utility>

#include "host/trace.h"

#ifdef HETSIM_PARALLEL_STD_THREADS
#include <atomic>
#include <thread>
#include <vector>
#else
#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>
#endif

namespace hetsim::parallel {

#ifdef HETSIM_PARALLEL_STD_THREADS

// Threads per parallel call in the std back end (set by the Simulation).
inline std::atomic<int>& std_thread_count() {
  static std::atomic<int> count{int(std::max(2u, std::thread::hardware_concurrency()))};
  return count;
}

// Calls body(chunk) for every chunk in [0, chunks), spread over threads.
template <class F>
void run_chunks(std::size_t chunks, F&& body) {
  const std::size_t threads = std::min<std::size_t>(chunks, std::size_t(std::max(1, std_thread_count().load())));
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t c; (c = next.fetch_add(1)) < chunks;) body(c);
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
}

template <class F>
void for_range(std::size_t begin, std::size_t end, std::size_t grain, F&& body, const char* span = nullptr) {
  if (end <= begin) return;
  const std::size_t chunks = (end - begin + grain - 1) / grain;
  run_chunks(chunks, [&](std::size_t c) {
    ScopedSpan s(span ? span : "parallel work", SpanKind::cpu);
    body(begin + c * grain, std::min(end, begin + (c + 1) * grain));
  });
}

template <class A, class B>
void invoke(A&& a, B&& b) {
  std::thread other([&] { a(); });
  b();
  other.join();
}

template <class T, class F, class C>
T reduce(std::size_t begin, std::size_t end, std::size_t grain, T identity, F&& body, C&& combine,
         const char* span = nullptr) {
  if (end <= begin) return identity;
  const std::size_t chunks = (end - begin + grain - 1) / grain;
  std::vector<T> partial(chunks, identity);
  run_chunks(chunks, [&](std::size_t c) {
    ScopedSpan s(span ? span : "parallel work", SpanKind::cpu);
    partial[c] = body(begin + c * grain, std::min(end, begin + (c + 1) * grain), identity);
  });
  T result = identity;
  for (const T& p : partial) result = combine(result, p);
  return result;
}

// The pool the phases run on: here each parallel call starts `threads`
// std::threads (0: the default count); a Simulation's work enters it
// through execute().
class WorkerPool {
 public:
  explicit WorkerPool(int threads) {
    if (threads > 0) std_thread_count() = threads;
  }
  template <class F>
  void execute(F&& work) {
    work();
  }
};

#else

// With `span`, each chunk is a span on the thread that ran it.
template <class F>
void for_range(std::size_t begin, std::size_t end, std::size_t grain, F&& body, const char* span = nullptr) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(begin, end, grain), [&](const tbb::blocked_range<std::size_t>& r) {
    ScopedSpan s(span ? span : "parallel work", SpanKind::cpu);
    body(r.begin(), r.end());
  });
}

template <class A, class B>
void invoke(A&& a, B&& b) {
  tbb::parallel_invoke(a, b);
}

// Only for exact, associative and commutative combines (min, integer sums):
// oneTBB's split points vary from run to run.
template <class T, class F, class C>
T reduce(std::size_t begin, std::size_t end, std::size_t grain, T identity, F&& body, C&& combine,
         const char* span = nullptr) {
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(begin, end, grain), identity,
      [&](const tbb::blocked_range<std::size_t>& r, T value) {
        ScopedSpan s(span ? span : "parallel work", SpanKind::cpu);
        return body(r.begin(), r.end(), value);
      },
      combine);
}

// The pool the phases run on, capped at `threads` (0: all cores); a
// Simulation's work enters it through execute().
class WorkerPool {
 public:
  // oneTBB runs at most default_concurrency() threads whatever an arena
  // asks, and an arena asking for more prints a warning on stderr; so a
  // larger `threads` asks for that many.
  explicit WorkerPool(int threads)
      : arena_(threads > 0 ? std::min(threads, tbb::info::default_concurrency()) : int(tbb::task_arena::automatic)) {}
  template <class F>
  void execute(F&& work) {
    arena_.execute(std::forward<F>(work));
  }

 private:
  tbb::task_arena arena_;
};

#endif

}  // namespace hetsim::parallel
