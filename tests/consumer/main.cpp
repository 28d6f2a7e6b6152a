// Embeds Hetsim through its public header only: loads a scene, runs it in
// the cpu mode and in the reference, and checks they agree bit for bit.
#include <cstdio>
#include <cstring>
#include <exception>

#include "hetsim/simulation.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer SCENE.json\n");
    return 2;
  }
  try {
    const hetsim::Scene scene = hetsim::load_scene(argv[1]);
    hetsim::Simulation cpu(scene, {hetsim::Mode::cpu, ""});
    hetsim::Simulation reference(scene, {hetsim::Mode::reference, ""});
    for (int s = 0; s < 200; ++s) {
      cpu.step();
      reference.step();
    }
    const auto& a = cpu.particles();
    const auto& b = reference.particles();
    if (a.size() != b.size() || std::memcmp(a.data(), b.data(), a.size() * sizeof a[0]) != 0) {
      std::fprintf(stderr, "consumer: the cpu mode and the reference differ\n");
      return 1;
    }
    std::printf("consumer: %zu particles, t = %.4f s, kinetic energy %.6g J, cpu = reference bit for bit\n", a.size(),
                cpu.time(), cpu.kinetic_energy());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
