// The window's live parameter panel (Dear ImGui over SDL_Renderer): the
// status, sliders for the liquid, gravity, the rocking and the particle
// count, and switches for the material, the solver, the modes and the view.
// Every change goes through the demo's own API (Controls' setters,
// Demo::restart_with, Demo::reset_count), so the state is kept and a value
// the scene refuses leaves the simulation running and shows why.
#pragma once

#include <SDL.h>

#include <functional>
#include <string>

#include "demos/wavemachine_controls.h"
#include "demos/wavemachine_scene_edits.h"

namespace hetsim::demo {

// The panel's particle count runs up to this (log slider); --count goes further.
inline constexpr int kPanelMaxCount = 50000;

class Panel {
 public:
  // An ImGui context over `window` and `renderer`. Throws std::runtime_error
  // when a backend cannot start.
  Panel(SDL_Window* window, SDL_Renderer* renderer);
  ~Panel();
  Panel(const Panel&) = delete;
  Panel& operator=(const Panel&) = delete;

  // Gives ImGui the event. True when the panel takes it (the mouse over the
  // panel or holding one of its widgets, the keyboard typing into one): the
  // event then does not go on to Controls::handle.
  bool handle(const SDL_Event& e);
  // Builds the panel, applies what changed, and draws it over the frame
  // (after the scene, before SDL_RenderPresent). `fps`: the window's frames/s.
  void draw(Demo& demo, Controls& controls, double fps);

 private:
  // A slider over a value of the running scene: it shows that value except
  // while held, and hands over its own when released after an edit.
  struct Held {
    float value = 0.0f;
    bool active = false;
  };
  bool slider(const char* label, Held& held, float now, float lo, float hi, const char* format, bool log);
  void status(Demo& demo, const Controls& controls, double fps);
  void liquid(Demo& demo);
  void rocking(Controls& controls);
  void particles_and_modes(Demo& demo, Controls& controls);
  // Demo::restart_with with the step chosen anew (choose_dt); says what
  // happened in the panel.
  void restart(Demo& demo, const std::string& what, const std::function<void(Scene&)>& change);
  void note_dropped(const Dropped& dropped);

  Held iterations_, viscosity_, relaxation_, stiffness_, near_stiffness_, gravity_, amplitude_, period_;
  int count_choice_ = 0;      // the particle count the reset button applies (0: not chosen yet)
  std::string applied_;       // the last change that restarted the simulation
  std::string dropped_note_;  // what the switch to sph took out
};

}  // namespace hetsim::demo
