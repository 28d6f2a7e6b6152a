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

// Whether `visits` tile [begin, end): sorted by start, each begins where the
// last ended, none twice, and together they cover the range.
::testing::AssertionResult tiles(std::vector<Visit> visits, std::size_t begin, std::size_t end) {
  std::sort(visits.begin(), visits.end(),
            [](const Visit& a, const Visit& b) { return a.lo < b.lo || (a.lo == b.lo && a.hi < b.hi); });
  std::size_t at = begin;
  for (const Visit& v : visits) {
    if (v.lo != at || v.hi < v.lo)
      return ::testing::AssertionFailure() << "a chunk [" << v.lo << ", " << v.hi << ") where one should start at " << at;
    at = v.hi;
  }
  if (at != end) return ::testing::AssertionFailure() << "the chunks end at " << at << ", not " << end;
  return ::testing::AssertionSuccess();
}

TEST(OwnedChunks, EveryIndexOnceWhoeverClaimsFirst) {
  const std::size_t huge = std::size_t(1) << 62;  // bounds that a product size * chunk would overflow
  for (std::size_t participants : {1u, 2u, 3u, 4u})
    for (std::size_t size : {std::size_t(0), std::size_t(1), std::size_t(5), std::size_t(1000), std::size_t(50001),
                             huge})
      for (std::size_t grain : {1u, 1024u})
        for (bool reversed : {false, true}) {
          const std::size_t begin = 7;
          parallel::OwnedChunks chunks(begin, begin + size, grain, participants);
          std::vector<Visit> all;
          for (std::size_t k = 0; k != participants; ++k) {
            const std::vector<Visit> mine = claims(chunks, reversed ? participants - 1 - k : k);
            all.insert(all.end(), mine.begin(), mine.end());
          }
          EXPECT_TRUE(claims(chunks, 0).empty());  // a participant that comes back finds nothing left
          EXPECT_TRUE(tiles(all, begin, begin + size))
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

TEST(OwnedChunks, AParticipantThatArrivesLateStartsOnItsOwnRunAndHelpsFromTheFarEnd) {
  // Participant 0 claims two of its chunks; then participant 1 arrives (its
  // claims run inside 0's visit, as if on another thread at that moment).
  parallel::OwnedChunks chunks(0, 80, 10, 2);
  std::vector<Visit> first, second;
  chunks.take(0, [&](std::size_t lo, std::size_t hi) {
    first.push_back({lo, hi});
    if (first.size() == 2) second = claims(chunks, 1);
  });
  ASSERT_EQ(first.size(), 2u);  // 1 took the rest
  EXPECT_EQ(first[0].lo, 0u);
  EXPECT_EQ(first[1].lo, 10u);
  ASSERT_EQ(second.size(), 6u);
  for (std::size_t k = 0; k != 4; ++k) EXPECT_EQ(second[k].lo, 40 + 10 * k);  // its own run first
  EXPECT_EQ(second[4].lo, 30u);  // then 0's, from the far end
  EXPECT_EQ(second[5].lo, 20u);
  std::vector<Visit> all = first;
  all.insert(all.end(), second.begin(), second.end());
  EXPECT_TRUE(tiles(all, 0, 80));
}

TEST(OwnedChunks, AParticipantsOwnRunIsItsShareOfTheRange) {
  // What keeps a thread on the same particles from phase to phase: its own
  // run is the same part of the range in every phase over that range.
  for (std::size_t participants : {1u, 2u, 3u, 4u}) {
    const std::size_t size = 50500;
    for (std::size_t t = 0; t != participants; ++t) {
      parallel::OwnedChunks chunks(0, size, 256, participants);  // t the first to claim
      std::vector<Visit> own = claims(chunks, t);
      ASSERT_GE(own.size(), parallel::OwnedChunks::kPerParticipant);
      own.resize(std::min<std::size_t>(own.size(), parallel::OwnedChunks::kPerParticipant));
      const std::size_t lo = own.front().lo, hi = own.back().hi;
      // Within one index a chunk: the remainder goes to the first chunks.
      const double slack = double(participants * parallel::OwnedChunks::kPerParticipant);
      EXPECT_NEAR(double(lo), double(size * t / participants), slack) << t << " of " << participants;
      EXPECT_NEAR(double(hi), double(size * (t + 1) / participants), slack) << t << " of " << participants;
      EXPECT_TRUE(tiles(own, lo, hi));
    }
  }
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
      // As the phases use them: one in each branch of an invoke at once.
      std::uint64_t left = 0, right = 0;
      const auto sum_of = [&](std::size_t lo, std::size_t hi) {
        return parallel::reduce_owned(
            lo, hi, 256, std::uint64_t(0),
            [&](std::size_t a, std::size_t b, std::uint64_t s) {
              for (std::size_t i = a; i != b; ++i) s += values[i];
              return s;
            },
            [](std::uint64_t a, std::uint64_t b) { return a + b; });
      };
      parallel::invoke([&] { left = sum_of(0, values.size() / 3); },
                       [&] { right = sum_of(values.size() / 3, values.size()); });
      EXPECT_EQ(left + right, serial_sum) << threads << " threads, in an invoke";
    });
  }
}

}  // namespace
}  // namespace hetsim
