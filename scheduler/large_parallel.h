// Large particles on the oneTBB pool. The work is split into fixed groups of
// kGroupSize large particles (never by thread count), each group writing
// only its own buffers:
//   - the force and torque on each of its large particles (large-large,
//     walls, bodies, large-small, see large_forces.h), and their rows of the
//     next contact table;
//   - the reactions on small particles, as (small index, force, torque)
//     entries sorted into kBuckets lists by small-index range.
// merge() then runs in parallel over buckets: each bucket's small particles
// receive their reactions group by group, so each small particle sums its
// reactions in ascending large index, exactly as the reference does. The
// merge touches only the entries written (and last step's, to clear them).
//
// Neighbour lists (docs/performance.md, "Neighbour lists"): where the scene
// has a skin, each large particle keeps the large ones within the skin of
// touching it, and the small ones within 1.5 skins, found when the lists
// were built. Each part is rebuilt in a step that finds a large particle
// moved more than 0.45 of the skin since that part's last build; the
// large-small part also in every step that rebuilds the small lists (or,
// where the small particles are not listed, would: the cpu mode tracks
// their drift alone), since it holds small slots and a small particle's
// drift is bounded within one of those lists' lives only; where those live
// one step at a time (sorting), the grid search serves that part instead.
// A small particle has then moved at most 0.9 of the skin since (0.45
// either side of its own lists' origin) and a large one 0.45, so no pair
// that touches can be missing. The listed sums keep the grid path's terms
// and order: the same bits.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "scheduler/large_broadphase.h"
#include "scheduler/large_forces.h"

namespace hetsim {

// How a step uses each part of the pool's lists (LargeParallel::list_use).
enum class PoolListUse { none, keep, rebuild };
struct PoolListUses {
  PoolListUse large = PoolListUse::none;  // large-large
  PoolListUse small = PoolListUse::none;  // large-small
  bool operator==(const PoolListUses&) const = default;
};

class LargeParallel {
 public:
  static constexpr std::size_t kGroupSize = 16;
  static constexpr std::size_t kBuckets = 64;

  LargeParallel(const LargeState& initial, std::size_t small_count, const PhysicsParams& physics);

  // This step's use of each part of the lists: none (the broadphase, the
  // grid), or the lists, rebuilt first where none were built since
  // forget_lists() or `large` has outgrown them, and for the large-small
  // part where the small lists are rebuilt (`small_lists_rebuilt`), unless
  // they were in the last step too: then the grid search serves it.
  using ListUse = PoolListUse;
  using ListUses = PoolListUses;
  ListUses list_use(bool small_listed, bool small_lists_rebuilt, const LargeState& large) const;
  // After an upload of other particles: the lists serve nothing.
  void forget_lists() {
    large_part_.built = small_part_.built = false;
    small_part_kept_ = true;
  }
  // Steps that rebuilt either part.
  long long list_builds() const { return list_builds_; }

  // The forces in two parts (large_forces.h), so that the first can run
  // before the small grid exists: large-large, walls and bodies, then
  // large-small added to them, with the reactions into the groups' buffers.
  // The contact table rows go to next_contacts (sized like large.contacts).
  void collide_without_small(const LargeState& large, std::vector<hs_contact>& next_contacts,
                             std::span<const hs_wall> walls, const BodyContacts& bodies, ListUses lists = {});
  // With the lists that collide_without_small() was given. `ordered`: the
  // same particles in cell order, where the caller has them, for four-wide
  // tests (the same sums).
  void collide_with_small(const LargeState& large, const SmallGridView& small,
                          const CellOrderedCopy* ordered = nullptr);
  // Whether collide_with_small() reads the small grid in this step: not
  // where the large-small lists serve, since the listed sums need only the
  // particles (positions, velocities, spins, ids) and the grid's geometry.
  // Then it may run before this step's grid is built.
  bool small_part_reads_grid() const { return lists_.small != ListUse::keep; }
  // Reactions into the dense external force and torque buffers the small
  // integration reads; entries no longer touched are cleared.
  void merge(std::span<hs_float2> external_force, std::span<float> external_torque);
  // The cpu mode's merge: each small particle's reactions summed as merge()
  // sums them, then added to its own load, as the integration adds merge()'s
  // buffers: the same bits, and the integration reads no external buffer
  // (12 bytes a particle; docs/performance.md, stop 34).
  void merge_into(Loads& small_load);
  // The summed loads (loads()), after the collisions; returns the failure of
  // a row that overflowed, as integrate_large() encodes it.
  unsigned int finish_contacts();
  const Loads& loads() const { return loads_; }
  // finish_contacts(), then the integration of large particles into `next`
  // (sized already, its contacts written by the collisions); the failure
  // code as in integrate_large().
  unsigned int integrate(const LargeState& current, LargeState& next);
  std::size_t reactions_last_step() const { return reactions_; }

 private:
  struct Reaction {
    std::uint32_t small;
    hs_float2 force_on_large;  // the small particle receives minus this
    float torque_on_small;
  };
  // Bucket b's reactions summed into force and torque at their small
  // indices, group by group (ascending large index), each index appended to
  // touched_[b]; returns how many.
  std::size_t sum_bucket(std::size_t b, hs_float2* force, float* torque);
  // bucket(b) for every bucket, in parallel (no two share a small index);
  // returns the sum of what it returns (merge() and merge_into()).
  template <class Bucket>
  std::size_t each_bucket(Bucket&& bucket);
  std::size_t bucket_of(std::uint32_t small) const {
    return std::size_t((std::uint64_t(small) * kBuckets) / std::max<std::uint64_t>(small_count_, 1));
  }

  PhysicsParams physics_;
  std::size_t small_count_;
  std::size_t groups_;
  LargeBroadphase broadphase_;
  struct ListPart {
    std::vector<hs_float2> origin;  // where each large particle was at the build
    bool built = false;
    ListUse use(const LargeState& large, float drift2) const;
  };
  ListUses lists_;                                       // this step's
  ListPart large_part_, small_part_;
  // The large-small part was kept in the step after its last build or
  // search, so the small lists lasted (true before any step).
  bool small_part_kept_ = true;
  std::vector<std::vector<std::uint32_t>> large_lists_;  // per large particle: large indices, ascending
  std::vector<std::vector<std::uint32_t>> small_lists_;  // per large particle: small slots
  long long list_builds_ = 0;
  std::vector<hs_disk_sum> sums_;
  Loads loads_;
  std::vector<std::vector<Reaction>> reactions_by_group_bucket_;  // [group * kBuckets + bucket]
  std::vector<std::vector<std::uint32_t>> touched_;              // per bucket: small indices written last merge
  Loads reaction_sums_;  // merge_into's, zero between steps
  std::size_t reactions_ = 0;
};

}  // namespace hetsim
