// What one step reports, and the error that stops a run that blew up.
#pragma once

#include <string>

#include "host/errors.h"
#include "host/modes.h"
#include "cl/integrate.h"
#include "cl/platform.h"

namespace hetsim {


// Particles found outside the domain during one step (they keep moving under
// gravity, walls and large particles, but leave the small grid).
struct OutsideReport {
  int small_count = 0;
  int large_count = 0;
  int first_small_id = -1;  // lowest id, -1 when none
  int first_large_id = -1;
};

// A non-finite value, or a particle that moved farther than its radius in one
// step. The simulation keeps the last good state (the state before the step).
class BlowUpError : public Error {
 public:
  BlowUpError(long long step, Group group, int id, int code, hs_float2 position, hs_float2 velocity,
              const std::string& hint);
  long long step() const { return step_; }
  Group group() const { return group_; }
  int id() const { return id_; }
  bool non_finite() const { return code_ == HS_STEP_NON_FINITE; }

 private:
  long long step_;
  Group group_;
  int id_;
  int code_;
};

}  // namespace hetsim
