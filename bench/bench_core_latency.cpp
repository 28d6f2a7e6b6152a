// The round trip of one cache line between two CPUs: what a phase pays
// for each line that another core wrote. On this project's 2-vCPU VM it
// tells the two states apart (docs/performance.md, "Owned chunks"): about
// 70-130 ns when the vCPUs share a cache, about 280-420 ns when they do not.
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

namespace {

// Pins the calling thread to `cpu`; false where the system refuses.
bool pin_to(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}

// The line the two threads bounce, alone on its cache line.
struct alignas(64) Turn {
  std::atomic<int> value{0};
};

// Median ns of a round trip (one write seen by the other CPU and answered)
// over `rounds` rounds of `trips` trips; < 0 where a thread could not be
// pinned (then nothing was timed).
double round_trip_ns(int cpu_a, int cpu_b, int trips, int rounds) {
  Turn turn;
  enum Start { waiting, go, stop };
  std::atomic<bool> other_pinned{false}, other_ready{false};
  std::atomic<int> start{waiting};
  std::thread other([&] {
    other_pinned = pin_to(cpu_b);
    other_ready = true;
    while (start == waiting) {
    }
    if (start == stop) return;
    for (int r = 0; r < rounds; ++r)
      for (int k = 0; k < trips; ++k) {
        while (turn.value.load(std::memory_order_acquire) != 1) {
        }
        turn.value.store(0, std::memory_order_release);
      }
  });
  while (!other_ready) {
  }
  const bool pinned = pin_to(cpu_a) && other_pinned;
  start = pinned ? go : stop;
  std::vector<double> per_round;
  for (int r = 0; pinned && r < rounds; ++r) {
    const auto began = std::chrono::steady_clock::now();
    for (int k = 0; k < trips; ++k) {
      turn.value.store(1, std::memory_order_release);
      while (turn.value.load(std::memory_order_acquire) != 0) {
      }
    }
    per_round.push_back(std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - began).count() /
                        trips);
  }
  other.join();
  if (!pinned) return -1.0;
  std::sort(per_round.begin(), per_round.end());
  return per_round[per_round.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The round trip of a cache line between two CPUs (median ns)"};
  int cpu_a = 0, cpu_b = 1, trips = 20000, rounds = 9;
  app.add_option("--cpu", cpu_a, "the first CPU (default 0)")->check(CLI::NonNegativeNumber);
  app.add_option("--other", cpu_b, "the second CPU (default 1)")->check(CLI::NonNegativeNumber);
  app.add_option("--trips", trips, "round trips a round (default 20000)")->check(CLI::PositiveNumber);
  app.add_option("--rounds", rounds, "rounds; the median is printed (default 9)")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  if (cpu_a == cpu_b) {
    std::fprintf(stderr, "bench_core_latency: --cpu and --other are both %d; name two different CPUs\n", cpu_a);
    return 2;
  }
  // A CPU this process may not run on (absent, or outside its affinity
  // mask) is refused before the threads start, rather than timed unpinned.
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) {
    std::fprintf(stderr, "bench_core_latency: cannot read this process's CPUs (sched_getaffinity failed)\n");
    return 1;
  }
  for (int cpu : {cpu_a, cpu_b})
    if (cpu >= CPU_SETSIZE || !CPU_ISSET(cpu, &allowed)) {
      std::fprintf(stderr, "bench_core_latency: CPU %d is not one this process may run on (it may use %d CPUs); "
                   "choose --cpu and --other among them (nproc)\n", cpu, CPU_COUNT(&allowed));
      return 2;
    }
  const double ns = round_trip_ns(cpu_a, cpu_b, trips, rounds);
  if (ns < 0) {
    std::fprintf(stderr, "bench_core_latency: the system refused to pin a thread to CPU %d or %d; nothing was timed\n",
                 cpu_a, cpu_b);
    return 1;
  }
  std::printf("CPU %d <-> CPU %d: round trip %.1f ns (median of %d rounds of %d)\n", cpu_a, cpu_b, ns, rounds, trips);
  return 0;
}
