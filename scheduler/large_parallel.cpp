#include "scheduler/large_parallel.h"

#include <stdexcept>

#include "cl/neighbours.h"
#include "host/reference.h"
#include "scheduler/parallel.h"
#include "scheduler/step_common.h"

namespace hetsim {

LargeParallel::LargeParallel(const LargeState& initial, std::size_t small_count, const PhysicsParams& physics)
    : physics_(physics),
      small_count_(small_count),
      groups_((initial.position.size() + kGroupSize - 1) / kGroupSize),
      broadphase_(initial.radius),
      sums_(initial.position.size()),
      reactions_by_group_bucket_(groups_ * kBuckets),
      touched_(kBuckets) {}

LargeParallel::ListUse LargeParallel::ListPart::use(const LargeState& large, float drift2) const {
  if (!built) return ListUse::rebuild;
  for (std::size_t i = 0; i < large.position.size(); ++i)
    if (hs_list_outgrown(large.position[i], origin[i], drift2)) return ListUse::rebuild;
  return ListUse::keep;
}

LargeParallel::ListUses LargeParallel::list_use(bool small_listed, bool small_lists_rebuilt,
                                                const LargeState& large) const {
  if (!small_listed) return {};
  const float drift2 = neighbour_list_drift2(physics_);
  if (!small_lists_rebuilt) return {large_part_.use(large, drift2), small_part_.use(large, drift2)};
  // Where the small lists live one step at a time (a new order every step,
  // with Z-order sorting), a large-small list would too: it costs more than
  // the search it replaces, so the search serves until they last again.
  return {large_part_.use(large, drift2), small_part_kept_ ? ListUse::rebuild : ListUse::none};
}

void LargeParallel::collide_without_small(const LargeState& large, std::vector<hs_contact>& next_contacts,
                                          std::span<const hs_wall> walls, const BodyContacts& bodies,
                                          ListUses lists) {
  lists_ = lists;
  const ListUse use = lists.large;
  const float skin = physics_.neighbour_skin;
  if (use == ListUse::rebuild) {
    large_part_.built = false;  // until the loop below is through
    large_part_.origin = large.position;
    large_lists_.resize(large.position.size());
  }
  if (use != ListUse::keep) broadphase_.build(large.position);
  parallel::for_range(0, groups_, 1, [&](std::size_t first_group, std::size_t last_group) {
    std::vector<std::uint32_t> others;
    for (std::size_t g = first_group; g != last_group; ++g) {
      const std::size_t end = std::min(large.position.size(), (g + 1) * kGroupSize);
      for (std::size_t i = g * kGroupSize; i < end; ++i) {
        if (use == ListUse::rebuild) {
          // Kept in ascending index, the order of the broadphase's candidates.
          broadphase_.candidates(i, large.position, others, skin);
          std::vector<std::uint32_t>& list = large_lists_[i];
          list.clear();
          for (const std::uint32_t j : others) {
            const float reach = large.radius[i] + large.radius[j] + skin;
            if (hs_within(large.position[j] - large.position[i], reach * reach)) list.push_back(j);
          }
        } else if (use == ListUse::none) {
          broadphase_.candidates(i, large.position, others);
        }
        sums_[i] = large_sum_begin(i, large, next_contacts, physics_);
        add_large_contacts_without_small(sums_[i], i, large, use == ListUse::none ? others : large_lists_[i],
                                         walls, bodies, physics_);
      }
    }
  }, "large-large collision");
  if (use == ListUse::rebuild) large_part_.built = true;
  if (lists.small == ListUse::rebuild) {
    small_part_.built = false;  // until collide_with_small() is through
    small_part_.origin = large.position;
    small_lists_.resize(large.position.size());
    small_part_kept_ = false;
  } else if (lists.small == ListUse::keep) {
    small_part_kept_ = true;
  } else if (lists.large != ListUse::none) {  // listed, but the search serves
    small_part_.built = small_part_kept_ = false;
  }
  if (use == ListUse::rebuild || lists.small == ListUse::rebuild) ++list_builds_;
}

void LargeParallel::collide_with_small(const LargeState& large, const SmallGridView& small,
                                       const CellOrderedCopy* ordered) {
  // A small particle may have moved 0.9 of the skin since the build, a
  // large one 0.45.
  const float small_margin = 1.5f * physics_.neighbour_skin;
  parallel::for_range(0, groups_, 1, [&](std::size_t first_group, std::size_t last_group) {
    std::vector<ListedSmall> touching;
    for (std::size_t g = first_group; g != last_group; ++g) {
      std::vector<Reaction>* buckets = &reactions_by_group_bucket_[g * kBuckets];
      for (std::size_t b = 0; b < kBuckets; ++b) buckets[b].clear();
      const std::size_t end = std::min(large.position.size(), (g + 1) * kGroupSize);
      for (std::size_t i = g * kGroupSize; i < end; ++i) {
        const auto on_small = [&](std::uint32_t j, hs_float2 fs, float torque) {
          buckets[bucket_of(j)].push_back({j, fs, torque});
        };
        if (lists_.small == ListUse::rebuild)
          build_large_small_list(i, large, small, physics_, small_margin, small_lists_[i]);
        if (lists_.small == ListUse::keep && i + 1 < end) prefetch_listed(small, small_lists_[i + 1]);
        if (lists_.small != ListUse::none)
          add_large_small_contacts_listed(sums_[i], i, large, small, physics_, small_lists_[i], touching, on_small);
        else if (ordered)
          add_large_small_contacts(sums_[i], i, large, small, physics_, on_small, ScanRowFourWide{*ordered});
        else
          add_large_small_contacts(sums_[i], i, large, small, physics_, on_small);
      }
    }
  }, "large-small collision");
  if (lists_.small == ListUse::rebuild) small_part_.built = true;
}

std::size_t LargeParallel::sum_bucket(std::size_t b, hs_float2* force, float* torque) {
  std::vector<std::uint32_t>& touched = touched_[b];
  std::size_t count = 0;
  for (std::size_t g = 0; g < groups_; ++g)
    for (const Reaction& reaction : reactions_by_group_bucket_[g * kBuckets + b]) {
      force[reaction.small] -= reaction.force_on_large;
      torque[reaction.small] += reaction.torque_on_small;
      touched.push_back(reaction.small);
      ++count;
    }
  return count;
}

template <class Bucket>
std::size_t LargeParallel::each_bucket(Bucket&& bucket) {
  return parallel::reduce(
      0, kBuckets, 1, std::size_t(0),
      [&](std::size_t first_bucket, std::size_t last_bucket, std::size_t count) {
        for (std::size_t b = first_bucket; b != last_bucket; ++b) count += bucket(b);
        return count;
      },
      [](std::size_t a, std::size_t b) { return a + b; }, "merge large-small forces");
}

void LargeParallel::merge(std::span<hs_float2> external_force, std::span<float> external_torque) {
  reactions_ = each_bucket([&](std::size_t b) {
    std::vector<std::uint32_t>& touched = touched_[b];
    for (std::uint32_t j : touched) {
      external_force[j] = hs_float2{0.0f, 0.0f};
      external_torque[j] = 0.0f;
    }
    touched.clear();
    return sum_bucket(b, external_force.data(), external_torque.data());
  });
}

void LargeParallel::merge_into(Loads& small_load) {
  if (small_load.force.size() < small_count_ || small_load.torque.size() < small_count_)
    throw std::logic_error("LargeParallel::merge_into: the loads are not the small particles'");
  reaction_sums_.resize(small_count_);  // new entries are zero, as every old one is
  hs_float2* sum_force = reaction_sums_.force.data();
  float* sum_torque = reaction_sums_.torque.data();
  reactions_ = each_bucket([&](std::size_t b) {
    std::vector<std::uint32_t>& touched = touched_[b];
    touched.clear();
    const std::size_t count = sum_bucket(b, sum_force, sum_torque);
    // load + sum, as the integration adds merge()'s buffers. An index met
    // again finds its sum zeroed, and adding +0 keeps the load: load + sum
    // is -0 only where both are, and a sum of reactions started from +0
    // never is.
    for (std::uint32_t j : touched) {
      small_load.force[j] = small_load.force[j] + sum_force[j];
      small_load.torque[j] = small_load.torque[j] + sum_torque[j];
      sum_force[j] = hs_float2{0.0f, 0.0f};
      sum_torque[j] = 0.0f;
    }
    touched.clear();  // nothing of the caller's is left to clear
    return count;
  });
}

unsigned int LargeParallel::finish_contacts() { return loads_of(sums_, loads_); }

unsigned int LargeParallel::integrate(const LargeState& current, LargeState& next) {
  const unsigned int contacts = finish_contacts();
  size_like(current, next);
  // min() is exact, associative and commutative: the result does not depend
  // on how the range is split.
  return std::min(contacts, parallel::reduce(
                                0, current.position.size(), 256, HS_NO_FAILURE,
                                [&](std::size_t lo, std::size_t hi, unsigned int failure) {
                                  return std::min(failure,
                                                  integrate_large_range(current, loads_, physics_, next, lo, hi));
                                },
                                [](unsigned int a, unsigned int b) { return std::min(a, b); }, "integrate large"));
}

}  // namespace hetsim
