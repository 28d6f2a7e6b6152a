// Four contacts of one small disk with other small disks under the spring
// law, computed at once: hs_add_disk_contact's and hs_spring_contact's
// operations (cl/contact.h), lane by lane, in the same order. Every
// operation is a single correctly rounded float operation or a select, and
// contraction is off (-ffp-contract=off), so each lane's load and history
// are the scalar functions' to the last bit; the caller sums the loads in
// the contacts' order, as hs_add_contact does. A particle touches about
// four others in a bed, so one batch holds most particles' contacts, and
// the square root, the division and the law's branches are paid once for
// four (docs/performance.md, "Four contacts at once").
#pragma once

#include "cl/hetsim_shared.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace hetsim {

inline constexpr unsigned int kContactLanes = 4;

// Lane k: the k-th contact's other disk, relative to disk i (d = x_j - x_i,
// v = v_j - v_i), its spin, and the contact's history from last step.
struct ContactBatch {
  alignas(16) float dx[kContactLanes], dy[kContactLanes];
  alignas(16) float vx[kContactLanes], vy[kContactLanes];
  alignas(16) float omega_j[kContactLanes];
  alignas(16) float shear[kContactLanes], roll[kContactLanes];
};

// Lane k: the k-th contact's load on disk i and its history for this step.
struct ContactBatchLoads {
  alignas(16) float fx[kContactLanes], fy[kContactLanes];
  alignas(16) float tangential[kContactLanes], rolling[kContactLanes];
  alignas(16) float shear[kContactLanes], roll[kContactLanes];
};

// The small-small contacts of one step: the disks' radius r (both sides),
// the pair damping and the law, with what the lanes share spread over them
// once (a chunk of the gather builds one).
class EqualDiskSprings {
 public:
  EqualDiskSprings(float radius, float damping, const hs_contact_law& law)
      : radius_(radius), damping_(damping), law_(law), rolling_radius_(radius * radius / (radius + radius)),
        k_r_(law.rolling_stiffness * rolling_radius_ * rolling_radius_) {
#if defined(__SSE2__)
    reach_ = _mm_set1_ps(radius + radius);
    radius_lanes_ = _mm_set1_ps(radius);
    inv_dt_ = _mm_set1_ps(law.inv_dt);
    dt_ = _mm_set1_ps(law.dt);
    stiffness_ = _mm_set1_ps(law.stiffness);
    damping_lanes_ = _mm_set1_ps(damping);
    c_t_ = _mm_set1_ps(damping * law.tangential_damping);
    friction_ = _mm_set1_ps(law.friction);
    tangential_stiffness_ = _mm_set1_ps(law.tangential_stiffness);
    rolling_limit_ = _mm_set1_ps(law.rolling_friction * rolling_radius_);
    minus_k_r_ = _mm_set1_ps(-k_r_);
    k_r_lanes_ = _mm_set1_ps(k_r_);
#endif
  }

  // The loads of a batch's contacts on disk i (spin omega_i), each touching
  // (hs_touching(d, 2 r)), under the spring law (law.spring).
  void loads(const ContactBatch& in, float omega_i, ContactBatchLoads& out) const {
    const hs_contact_law& law = law_;
    const float ri = radius_;
#if defined(__SSE2__)
    const __m128 sign = _mm_set1_ps(-0.0f);
    const auto neg = [&](__m128 a) { return _mm_xor_ps(a, sign); };
    const auto select = [](__m128 mask, __m128 a, __m128 b) {
      return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b));
    };
    const __m128 dx = _mm_load_ps(in.dx), dy = _mm_load_ps(in.dy);
    const __m128 vx = _mm_load_ps(in.vx), vy = _mm_load_ps(in.vy);
    const __m128 omega_j = _mm_load_ps(in.omega_j);
    // hs_add_disk_contact
    const __m128 dist = _mm_sqrt_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)));
    const __m128 inv_dist = _mm_div_ps(_mm_set1_ps(1.0f), dist);
    const __m128 nx = _mm_mul_ps(dx, inv_dist), ny = _mm_mul_ps(dy, inv_dist);
    const __m128 overlap = _mm_sub_ps(reach_, dist);
    // hs_add_contact: surface_speed = omega_i arm_i + omega_j r_j
    const __m128 surface_speed = _mm_add_ps(_mm_set1_ps(omega_i * ri), _mm_mul_ps(omega_j, radius_lanes_));
    const __m128 roll_rate = _mm_sub_ps(_mm_set1_ps(omega_i), omega_j);
    // hs_spring_contact
    const __m128 v_n = _mm_add_ps(_mm_mul_ps(vx, nx), _mm_mul_ps(vy, ny));
    const __m128 v_cap = _mm_mul_ps(overlap, inv_dt_);
    const __m128 v_damped =
        select(_mm_cmpgt_ps(v_n, v_cap), v_cap, select(_mm_cmplt_ps(v_n, neg(v_cap)), neg(v_cap), v_n));
    const __m128 repulsion = _mm_sub_ps(_mm_mul_ps(stiffness_, overlap), _mm_mul_ps(damping_lanes_, v_damped));
    const __m128 normal_load = select(_mm_cmplt_ps(repulsion, _mm_setzero_ps()), neg(repulsion), repulsion);
    const __m128 tx = neg(ny), ty = nx;
    const __m128 u = _mm_sub_ps(_mm_add_ps(_mm_mul_ps(vx, tx), _mm_mul_ps(vy, ty)), surface_speed);
    __m128 tangential = _mm_setzero_ps(), shear = _mm_setzero_ps();
    if (law.friction > 0.0f) {
      const __m128 limit = _mm_mul_ps(friction_, normal_load);
      shear = _mm_add_ps(_mm_load_ps(in.shear), _mm_mul_ps(u, dt_));
      tangential = _mm_add_ps(_mm_mul_ps(tangential_stiffness_, shear), _mm_mul_ps(c_t_, u));
      const __m128 capped = _mm_or_ps(_mm_cmpgt_ps(tangential, limit), _mm_cmplt_ps(tangential, neg(limit)));
      const __m128 at_limit = select(_mm_cmpgt_ps(tangential, _mm_setzero_ps()), limit, neg(limit));
      const __m128 cut_shear = law.tangential_stiffness > 0.0f
                                   ? _mm_div_ps(_mm_sub_ps(at_limit, _mm_mul_ps(c_t_, u)), tangential_stiffness_)
                                   : _mm_setzero_ps();
      tangential = select(capped, at_limit, tangential);
      shear = select(capped, cut_shear, shear);
    }
    __m128 rolling = _mm_setzero_ps(), roll = _mm_setzero_ps();
    if (law.rolling_friction > 0.0f) {
      const __m128 limit = _mm_mul_ps(rolling_limit_, normal_load);
      roll = _mm_add_ps(_mm_load_ps(in.roll), _mm_mul_ps(roll_rate, dt_));
      rolling = _mm_mul_ps(minus_k_r_, roll);
      const __m128 capped = _mm_or_ps(_mm_cmpgt_ps(rolling, limit), _mm_cmplt_ps(rolling, neg(limit)));
      const __m128 at_limit = select(_mm_cmpgt_ps(rolling, _mm_setzero_ps()), limit, neg(limit));
      rolling = select(capped, at_limit, rolling);
      roll = select(capped, _mm_div_ps(neg(at_limit), k_r_lanes_), roll);
    }
    const __m128 minus_repulsion = neg(repulsion);
    _mm_store_ps(out.fx, _mm_add_ps(_mm_mul_ps(nx, minus_repulsion), _mm_mul_ps(tx, tangential)));
    _mm_store_ps(out.fy, _mm_add_ps(_mm_mul_ps(ny, minus_repulsion), _mm_mul_ps(ty, tangential)));
    _mm_store_ps(out.tangential, tangential);
    _mm_store_ps(out.rolling, rolling);
    _mm_store_ps(out.shear, shear);
    _mm_store_ps(out.roll, roll);
#else
    const float rj = radius_, reach = ri + rj;
    for (unsigned int k = 0; k < kContactLanes; ++k) {
      const hs_float2 d{in.dx[k], in.dy[k]};
      const float dist = hs_sqrt(d.x * d.x + d.y * d.y);
      const float inv_dist = 1.0f / dist;
      hs_contact h{0, in.shear[k], in.roll[k]};
      const hs_contact_load load = hs_spring_contact(d * inv_dist, reach - dist, hs_float2{in.vx[k], in.vy[k]},
                                                     omega_i * ri + in.omega_j[k] * rj, omega_i - in.omega_j[k],
                                                     rolling_radius_, damping_, law, &h);
      out.fx[k] = load.force.x;
      out.fy[k] = load.force.y;
      out.tangential[k] = load.tangential;
      out.rolling[k] = load.rolling;
      out.shear[k] = h.shear;
      out.roll[k] = h.roll;
    }
#endif
  }

  float damping() const { return damping_; }

 private:
  float radius_, damping_;
  hs_contact_law law_;
  float rolling_radius_;  // R* = r r / 2 r, as hs_add_disk_contact finds it
  float k_r_;             // k_r = (k_r / R*^2) R* R*, as hs_spring_contact finds it
#if defined(__SSE2__)
  __m128 reach_, radius_lanes_, inv_dt_, dt_, stiffness_, damping_lanes_, c_t_, friction_, tangential_stiffness_,
      rolling_limit_, minus_k_r_, k_r_lanes_;
#endif
};

}  // namespace hetsim
