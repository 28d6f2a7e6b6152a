// The owned chunks of the CPU phases (scheduler/parallel.h): every index
// once, each participant's own run first, and reductions that do not
// depend on who took what.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <vector>

#include "scheduler/parallel.h"

namespace hetsim {
namespace {

struct Visit {
  std::size_t lo, hi;
};

// The chunks `me` claims, in the order it claims them.
std::vector<Visit> claims(parallel::OwnedChunks& chunks, std::size_t me) {
  std::vector<Visit> seen;
  chunks.take(me, [&](std::size_t lo, std::size_t hi) { seen.push_back({lo, hi}); });
  return seen;
}

TEST(OwnedChunks, EveryIndexOnceWhoeverClaimsFirst) {
  for (std::size_t participants : {1u, 2u, 3u, 4u})
    for (std::size_t size : {0u, 1u, 5u, 1000u, 50001u})
      for (std::size_t grain : {1u, 1024u})
        for (bool reversed : {false, true}) {
          const std::size_t begin = 7;
          parallel::OwnedChunks chunks(begin, begin + size, grain, participants);
          std::vector<int> hits(size, 0);
          for (std::size_t k = 0; k != participants; ++k) {
            const std::size_t me = reversed ? participants - 1 - k : k;
            for (const Visit& v : claims(chunks, me)) {
              ASSERT_LE(begin, v.lo);
              ASSERT_LE(v.lo, v.hi);
              ASSERT_LE(v.hi, begin + size);
              for (std::size_t i = v.lo; i != v.hi; ++i) ++hits[i - begin];
            }
          }
          // A participant that comes back finds nothing left.
          EXPECT_TRUE(claims(chunks, 0).empty());
          EXPECT_TRUE(std::all_of(hits.begin(), hits.end(), [](int h) { return h == 1; }))
              << participants << " participants, size " << size << ", grain " << grain;
        }
}

TEST(OwnedChunks, AParticipantTakesItsOwnRunInOrderThenTheOthersFromTheirFarEnds) {
  // 2 participants, 4 chunks each of 10 indices: participant 1 owns 40..79.
  parallel::OwnedChunks chunks(0, 80, 10, 2);
  const std::vector<Visit> seen = claims(chunks, 1);
  ASSERT_EQ(seen.size(), 8u);
  for (std::size_t k = 0; k != 4; ++k) EXPECT_EQ(seen[k].lo, 40 + 10 * k);   // its own, ascending
  for (std::size_t k = 0; k != 4; ++k) EXPECT_EQ(seen[4 + k].lo, 30 - 10 * k);  // then 0's, from the end
}

TEST(OwnedChunks, TheSameRangeSplitsTheSameWayInEveryPhase) {
  // What keeps a thread on the same particles from phase to phase: two
  // phases over one range give participant t the same run.
  parallel::OwnedChunks first(0, 50500, 1024, 2), second(0, 50500, 1024, 2);
  const std::vector<Visit> a = claims(first, 0), b = claims(second, 0);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k != a.size() / 2; ++k) {  // its own run
    EXPECT_EQ(a[k].lo, b[k].lo);
    EXPECT_EQ(a[k].hi, b[k].hi);
  }
  EXPECT_EQ(a[a.size() / 2 - 1].hi, 50500u / 2);
}

TEST(OwnedChunks, ReductionsOnThePoolMatchTheSerialOnes) {
  std::vector<std::uint64_t> values(100003);
  std::iota(values.begin(), values.end(), 1);
  values[31337] = 0;  // the minimum
  const std::uint64_t serial_sum = std::accumulate(values.begin(), values.end(), std::uint64_t(0));
  for (int threads : {1, 2, 4}) {
    parallel::WorkerPool pool(threads);
    pool.execute([&] {
      const std::uint64_t sum = parallel::reduce_owned(
          0, values.size(), 1024, std::uint64_t(0),
          [&](std::size_t lo, std::size_t hi, std::uint64_t s) {
            for (std::size_t i = lo; i != hi; ++i) s += values[i];
            return s;
          },
          [](std::uint64_t a, std::uint64_t b) { return a + b; });
      EXPECT_EQ(sum, serial_sum) << threads << " threads";
      const bool any_zero = parallel::reduce_owned(
          0, values.size(), 1024, false,
          [&](std::size_t lo, std::size_t hi, bool seen) {
            for (std::size_t i = lo; i != hi && !seen; ++i) seen = values[i] == 0;
            return seen;
          },
          [](bool a, bool b) { return a || b; });
      EXPECT_TRUE(any_zero) << threads << " threads";
      std::vector<int> writes(values.size(), 0);
      parallel::for_owned(0, writes.size(), 1024, [&](std::size_t lo, std::size_t hi) {
        for (std::size_t i = lo; i != hi; ++i) ++writes[i];
      });
      EXPECT_TRUE(std::all_of(writes.begin(), writes.end(), [](int w) { return w == 1; })) << threads << " threads";
    });
  }
}

}  // namespace
}  // namespace hetsim
