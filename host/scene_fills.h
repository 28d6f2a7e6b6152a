// Fills (docs/scenes.md): validated fills of small and large particles,
// waiting to be expanded, and their expansion into explicit particles that
// overlap neither each other nor the bodies. Internal to scene loading
// (host/scene.cpp reads the fills, host/scene_fills.cpp expands them).
//
// All layout arithmetic is done in double on the float values that end up in
// the Scene, and every random number comes from std::mt19937_64 (whose output
// the standard fixes) converted to [0, 1) by hand, so a scene expands to the
// same bytes on every platform.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "host/scene.h"
#include "host/scene_json.h"

namespace hetsim::scene_detail {

constexpr std::uint64_t kMaxSmall = 100'000'000;
constexpr std::uint64_t kMaxLarge = 10'000'000;
// Random placement tries shared by all large fills of a scene (docs/scenes.md,
// "Large fills"): a fixed part, ample for a crowded fill of a few thousand
// (scenes/fluid_large.json, 47% covered, takes 27,175 tries for 300 disks),
// and a part per particle, so the work is bounded by the count whether or
// not a fill jams.
constexpr std::uint64_t kLargeTriesFixed = 1'000'000;
constexpr std::uint64_t kLargeTriesPerParticle = 10;
// Lattice points a small fill may skip (covered by large particles or
// bodies); with the particle limit, this bounds a fill's walk.
constexpr std::uint64_t kMaxSkippedLatticePoints = 10'000'000;

struct Rect {
  double x0, y0, x1, y1;
  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
};

// A validated fill, waiting to be expanded. `spec` points into the parsed
// JSON (alive for the whole read) so expansion errors can quote values.
struct SmallFill {
  const json* spec;
  std::string path;
  Rect rect;
  std::optional<std::uint64_t> count;
  double spacing;
  std::array<float, 2> velocity;
  double jitter;
  std::uint64_t seed;
};

struct LargeFill {
  const json* spec;
  std::string path;
  Rect rect;
  std::uint64_t count;
  double rmin, rmax;
  std::array<float, 2> velocity;
  std::uint64_t seed;
};

// Adding `more` particles to `used` (<= limit) must stay within `limit`;
// written so that an absurd `more` cannot wrap around.
void check_room(const Reader& in, std::uint64_t used, std::uint64_t more, std::uint64_t limit, const char* kind,
                const std::string& path, const json* value);

// Adds the fills' particles to `scene` (its domain, small radius, bodies and
// listed particles already read): the large fills first, then the small
// fills, which step around the large particles. Failures go through `in`.
void expand_fills(Scene& scene, const std::vector<LargeFill>& large_fills, const std::vector<SmallFill>& small_fills,
                  const Reader& in);

}  // namespace hetsim::scene_detail
