// The wave machine's state and controls: the options, the simulation it
// steps (restarted, state carried over, when a mode changes), the tank's
// rocking, and the window's keys and mouse.
#pragma once

#include <SDL.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "demos/wavemachine_renderer.h"
#include "hetsim/simulation.h"

namespace hetsim::demo {

struct Options {
  std::string scene = std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine.json";
  bool headless = false;
  int frames = 120;
  int steps_per_frame = 40;
  std::string out = "wavemachine-frames";
  Mode mode = Mode::hetero;
  MemoryMode memory = MemoryMode::shared;
  int width = 1280, height = 720;
  bool bench = false;
};

// The simulation the demo shows, and the time of its steps.
struct Demo {
  Options options;
  Scene scene;
  std::unique_ptr<Simulation> sim;
  std::vector<double> step_ms;
  std::int64_t last_step_start_ns = 0, last_step_end_ns = 0;  // for the mini-timeline

  // A new simulation from `from` in the options' modes.
  void start(const Scene& from);
  // Steps one frame; false after a blow-up (reported, the last good state stays).
  bool advance();
  // The median of the last 200 steps' ms.
  double recent_step_ms() const;
};

// The rocking of wall group 0 (the tank): amplitude in degrees and period in
// seconds, 0 where it does not rock.
float rocking_amplitude_deg(const Simulation& sim);
float rocking_period(const Simulation& sim);
// Changes the rocking, keeping the tank's angle continuous: the sine's
// argument is kept at the current time (period), and amplitude changes are
// applied in small steps by the caller.
void set_rocking(Simulation& sim, float amplitude_deg, float period);

// The window's keys and mouse. Space pauses, S steps one frame, R resets,
// M switches the memory mode, E cycles the execution mode, Up/Down change
// the rocking amplitude, Left/Right its period, T toggles the mini-timeline,
// P asks for a screenshot, Esc or closing the window quits. The left mouse
// button drags a large particle (pressed on one) or stirs with a disk that
// pushes particles and bodies (pressed anywhere else).
class Controls {
 public:
  explicit Controls(Demo& demo);
  // One event. `view` is this frame's; `pixels_per_point` the renderer's
  // pixels per window point (high DPI), in x and y.
  void handle(const SDL_Event& e, const View& view, std::array<float, 2> pixels_per_point);
  // Once a frame, after the events: eases the amplitude a step towards its
  // target (so the tank never jumps) and, unless paused, steps a frame.
  // Returns the amplitude before easing, for the panel.
  float advance_frame();

  bool quit() const { return quit_; }
  bool timeline() const { return timeline_; }
  float period() const { return period_; }
  // True once after each P.
  bool take_screenshot();

 private:
  void key(SDL_Keycode key);

  Demo& demo_;
  bool paused_ = false, quit_ = false, single_ = false, timeline_ = false, screenshot_ = false;
  int dragged_ = -1;  // the large particle the mouse holds
  bool stirring_ = false;
  float target_amplitude_, period_;
};

}  // namespace hetsim::demo
