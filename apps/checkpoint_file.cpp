#include "apps/checkpoint_file.h"

#include "apps/output_file.h"
#include "hetsim/checkpoint.h"

namespace hetsim {

void write_checkpoint_file(const std::string& path, Simulation& sim) {
  OutputFile file(path);
  file.write(encode_checkpoint(sim.state(), sim.scene_identity()));
  file.commit();
}

}  // namespace hetsim
