// `hetsim run --vtk DIR`: a time series for ParaView (docs/outputs.md). Each
// written step adds, in DIR, particles_STEP.vtp (the particles as points),
// bodies_STEP.vtp (the free bodies as polygons; scenes with bodies) and
// walls_STEP.vtp (the wall segments as lines; scenes with walls), VTK XML
// PolyData in ASCII, and rewrites particles.pvd, bodies.pvd and walls.pvd,
// the collections that list every written file with its simulated time.
// Every file is an OutputFile (temporary file, then rename), and a
// collection is rewritten only after its step's file is in place, so DIR
// always holds complete files and collections that name only them.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "apps/output_file.h"
#include "hetsim/simulation.h"

namespace hetsim {

class VtkSeries {
 public:
  // Creates DIR and its missing parents and checks that files can be made
  // there; throws Error("cannot write 'DIR/particles.pvd': ...") otherwise.
  explicit VtkSeries(std::string dir);
  // The folders it created are removed again when nothing was written in
  // them (a bad scene, a device error before the first step).
  ~VtkSeries();
  VtkSeries(const VtkSeries&) = delete;
  VtkSeries& operator=(const VtkSeries&) = delete;

  // The files of step sim.steps_taken() and the rewritten collections.
  // Throws Error("writing 'PATH' failed: ...") (the step's files that were
  // committed stay, and the collections name only the steps before).
  void write_step(Simulation& sim);

  // The last step written (nullopt: none yet), how many and their total
  // wall-clock ms.
  std::optional<long long> last_step() const { return last_step_; }
  long long steps_written() const { return steps_written_; }
  double write_ms() const { return write_ms_; }

  // A circle body is drawn as a regular polygon of this many sides.
  static constexpr int kCircleSides = 32;

 private:
  struct Collection {
    std::string name;  // "particles": particles.pvd, particles_STEP.vtp
    std::string entries;  // the <DataSet> lines so far
  };
  std::string path_of(const std::string& file) const { return dir_ + "/" + file; }
  // Writes `text` as DIR/NAME_STEP.vtp and rewrites NAME.pvd with it.
  void add(Collection& series, long long step, double time, const std::string& text);
  void remove_created();  // those still empty, innermost first

  std::string dir_;
  std::vector<std::string> created_;  // the folders made, outermost first
  Collection particles_{"particles", ""}, bodies_{"bodies", ""}, walls_{"walls", ""};
  std::optional<hs_sph_params> sph_;  // the sph solver's constants, for the pressure
  std::optional<long long> last_step_;
  long long steps_written_ = 0;
  double write_ms_ = 0.0;
};

}  // namespace hetsim
