// Writing a checkpoint file (hetsim/checkpoint.h) whole or not at all:
// a temporary file beside it, renamed over it once written and closed, so a
// crash or a full disk never leaves a torn checkpoint.
#pragma once

#include <string>

#include "hetsim/simulation.h"

namespace hetsim {

// Throws Error("cannot write 'PATH': ..." / "writing 'PATH' failed: ...").
void write_checkpoint_file(const std::string& path, Simulation& sim);

}  // namespace hetsim
