// The one dispatch point for parallel work on the CPU. Two back ends:
//   - oneTBB (the default);
//   - std::thread (build with -DHETSIM_PARALLEL_STD_THREADS=ON), whose
//     synchronisation ThreadSanitizer sees; the race-check build uses it,
//     since the distribution's libtbb is not instrumented.
// Every body depends only on its own range, and reductions combine in a
// fixed order, so results never depend on the back end or thread count.
// The small particles' phases split their range into owned chunks
// (reduce_owned, for_owned), so that a thread keeps the same particles from
// one phase to the next.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <memory>
#include <utility>
#include <vector>

#include "host/trace.h"

#ifdef HETSIM_PARALLEL_STD_THREADS
#include <thread>
#else
#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>
#include <tbb/partitioner.h>
#endif

namespace hetsim::parallel {

// [begin, end) in chunks owned by participants (threads): participant t
// owns the t-th run of chunks. Each takes its own chunks in order, then
// the others' from their far ends. So a phase split this way touches the
// same part of the arrays on the same thread as every other phase split
// this way over the same range, whatever the load: on a machine whose cores
// are far apart, a line that another core wrote costs several times one in
// the core's own cache (docs/performance.md, "Owned chunks").
class OwnedChunks {
 public:
  static constexpr std::size_t kPerParticipant = 32;
  OwnedChunks(std::size_t begin, std::size_t end, std::size_t grain, std::size_t participants)
      : begin_(begin), size_(end - begin), participants_(std::max<std::size_t>(1, participants)) {
    const std::size_t chunks = std::max<std::size_t>(1, size_ / std::max<std::size_t>(1, grain));
    per_ = std::max<std::size_t>(1, std::min(kPerParticipant, chunks / participants_));
    runs_ = std::make_unique<Run[]>(participants_);
  }
  std::size_t participants() const { return participants_; }
  // Runs visit(lo, hi) for every chunk that participant `me` claims.
  template <class Visit>
  void take(std::size_t me, Visit&& visit) {
    me %= participants_;
    for (std::size_t k = 0; k != per_; ++k) claim(me, k, visit);
    for (std::size_t other = 1; other != participants_; ++other)
      for (std::size_t k = per_; k-- != 0;) claim((me + other) % participants_, k, visit);
  }

 private:
  // A participant's claims on a cache line of their own: the owner's claims
  // stay in its core, and a thief reads before it writes another's line.
  struct alignas(64) Run {
    std::atomic<bool> claimed[kPerParticipant] = {};
  };
  template <class Visit>
  void claim(std::size_t owner, std::size_t k, Visit& visit) {
    std::atomic<bool>& flag = runs_[owner].claimed[k];
    if (flag.load(std::memory_order_relaxed) || flag.exchange(true, std::memory_order_relaxed)) return;
    const std::size_t c = owner * per_ + k;
    visit(bound(c), bound(c + 1));
  }
  // Where chunk c starts: the range in participants * per_ near-equal
  // pieces, without a product that could overflow.
  std::size_t bound(std::size_t c) const {
    const std::size_t chunks = participants_ * per_, piece = size_ / chunks, extra = size_ % chunks;
    return begin_ + piece * c + std::min(c, extra);
  }
  std::size_t begin_, size_, participants_, per_ = 1;
  std::unique_ptr<Run[]> runs_;
};

// Each participant's value of a reduce over OwnedChunks, a cache line apart
// (and never a packed vector<bool>).
template <class T>
class OwnedShares {
 public:
  OwnedShares(const OwnedChunks& chunks, T identity)
      : identity_(identity), shares_(chunks.participants(), Share{identity}) {}
  // Participant me's chunks, each one span. Their value is gathered apart
  // and combined into me's share at the end, so that a second task of the
  // same thread (were a body ever to wait inside the pool and run one)
  // could not overwrite it.
  template <class F, class C>
  void take(OwnedChunks& chunks, std::size_t me, F& body, C& combine, const char* span) {
    me %= shares_.size();
    T value = identity_;
    chunks.take(me, [&](std::size_t lo, std::size_t hi) {
      ScopedSpan s(span ? span : "parallel work", SpanKind::cpu);
      value = body(lo, hi, value);
    });
    shares_[me].value = combine(shares_[me].value, value);
  }
  // The participants' values combined in participant order.
  template <class C>
  T combined(C& combine) const {
    T result = identity_;
    for (const Share& s : shares_) result = combine(result, s.value);
    return result;
  }

 private:
  struct alignas(64) Share {
    T value;
  };
  T identity_;
  std::vector<Share> shares_;
};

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

// reduce over OwnedChunks, a participant to each of run_chunks' chunks
// (this back end starts its threads afresh on every call, so the ownership
// keeps no cache warm here; it runs for the race check).
template <class T, class F, class C>
T reduce_owned(std::size_t begin, std::size_t end, std::size_t grain, T identity, F&& body, C&& combine,
               const char* span = nullptr) {
  if (end <= begin) return identity;
  OwnedChunks chunks(begin, end, grain, std::size_t(std::max(1, std_thread_count().load())));
  OwnedShares<T> shares(chunks, identity);
  run_chunks(chunks.participants(), [&](std::size_t me) { shares.take(chunks, me, body, combine, span); });
  return shares.combined(combine);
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

// reduce over OwnedChunks: the arena's thread in slot t is participant t.
// One task per participant, each claiming for the thread that runs it, so
// a thread that arrives late (busy in another branch of an invoke) finds
// its chunks taken and helps with what is left.
template <class T, class F, class C>
T reduce_owned(std::size_t begin, std::size_t end, std::size_t grain, T identity, F&& body, C&& combine,
               const char* span = nullptr) {
  if (end <= begin) return identity;
  OwnedChunks chunks(begin, end, grain, std::size_t(tbb::this_task_arena::max_concurrency()));
  OwnedShares<T> shares(chunks, identity);
  tbb::parallel_for(
      std::size_t(0), chunks.participants(),
      [&](std::size_t) {
        const int slot = tbb::this_task_arena::current_thread_index();
        shares.take(chunks, slot < 0 ? 0 : std::size_t(slot), body, combine, span);
      },
      tbb::static_partitioner());
  return shares.combined(combine);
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

// body(lo, hi) over OwnedChunks.
template <class F>
void for_owned(std::size_t begin, std::size_t end, std::size_t grain, F&& body, const char* span = nullptr) {
  reduce_owned(
      begin, end, grain, 0,
      [&](std::size_t lo, std::size_t hi, int) {
        body(lo, hi);
        return 0;
      },
      [](int, int) { return 0; }, span);
}

}  // namespace hetsim::parallel
