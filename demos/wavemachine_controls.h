// The wave machine's state and controls: the options, the simulation it
// steps (restarted, state carried over, when a mode changes), the tank's
// rocking, and the window's keys and mouse.
#pragma once

#include <SDL.h>

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "demos/wavemachine_renderer.h"
#include "hetsim/simulation.h"

namespace hetsim::demo {

struct Options {
  std::string scene = std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine_live.json";
  std::optional<int> count;  // the liquid's particle count (rescales the scene's first small fill)
  bool headless = false;
  double seconds = 4.0;                 // headless: simulated seconds to film (one rocking period)
  std::optional<int> frames;            // headless: frames to write (default: to cover `seconds`)
  std::optional<int> steps_per_frame;   // default: a frame every kFilmFrameSeconds (headless), real time (window)
  std::string out = "wavemachine-frames";
  std::string stats;  // headless: a CSV line per frame (time, tank angle, the small particles' centre)
  Mode mode = Mode::hetero;
  bool mode_given = false;  // --mode was given (else main chooses by the device)
  MemoryMode memory = MemoryMode::shared;
  int width = 1280, height = 720;
  bool bench = false;
};

// Headless frames are this far apart in simulated time and shown as long in
// the GIF, so the film plays in real time.
inline constexpr double kFilmFrameSeconds = 0.04;
// The range of --count and of the panel's particle count.
// At 1,000 the liquid's radius is 25 mm, below the live scene's large
// particles (40 to 70 mm); at 500 (35 mm) a large one was squeezed out
// within 0.16 s: a boundary disk must stay larger than the liquid's
// particles.
inline constexpr int kMinDemoCount = 1000, kMaxDemoCount = 1000000;
// In a window, a frame advances the simulation by the wall time since the
// last one, but by no more than this (a stall is not caught up).
inline constexpr double kMaxFrameLag = 0.1;

// The scene at `path`, its first small fill at `count` particles when given:
// the fill's spacing and the small radius scaled by sqrt(count0 / count)
// (the same depth), and a given dt with the spacing (the fluid's Courant
// rule). Throws SceneError naming the file and field.
Scene load_demo_scene(const std::string& path, std::optional<int> count);

// The simulation the demo shows, and the time of its steps.
struct Demo {
  Options options;
  Scene scene;  // as loaded: R resets to it
  std::unique_ptr<Simulation> sim;
  std::vector<double> step_ms;
  std::int64_t last_step_start_ns = 0, last_step_end_ns = 0;  // for the mini-timeline
  std::string message;  // the last refused change, for the panel ("" when none)

  // A new simulation from `from` in the options' modes.
  void start(const Scene& from);
  // Steps `steps` steps; false after a blow-up (reported, the last good state stays).
  bool advance(int steps);
  // Steps while `owed_s` holds a whole step and the next step (expected to
  // take as long as the last) fits in `budget_s` of wall time, at least one
  // step; each step's dt comes off owed_s. Returns false after a blow-up.
  bool advance_for(double& owed_s, double budget_s);
  // The median of the last 200 steps' ms.
  double recent_step_ms() const;

  // Starts from `next`; where the scene refuses it, keeps the running
  // simulation and sets `message` ("what: why").
  bool start_or_refuse(const std::string& what, const Scene& next);
  // Restarts from the current state with `changed` applied to a copy of it
  // (gravity, the fluid's parameters, the material); `what` names the change
  // in the message when the scene refuses it (the simulation then stays).
  bool restart_with(const std::string& what, const std::function<void(Scene&)>& changed);
  // Reloads the scene file with the liquid at `count` particles.
  bool reset_count(int count);
};

// The rocking of wall group 0 (the tank): amplitude in degrees and period in
// seconds, 0 where it does not rock.
float rocking_amplitude_deg(const Simulation& sim);
float rocking_period(const Simulation& sim);
// The tank's (wall group 0's) angle now, degrees; 0 without walls.
double tank_angle_deg(const Simulation& sim);
// The small particles' centre of mass (their mean position: one mass).
std::array<double, 2> small_centre(Simulation& sim);
// Changes the rocking, keeping the tank's angle continuous: the sine's
// argument is kept at the current time (period), and amplitude changes are
// applied in small steps by the caller.
void set_rocking(Simulation& sim, float amplitude_deg, float period);

// The window's keys and mouse. Space pauses, S steps one frame, R resets,
// M switches the memory mode, E cycles the execution mode, Up/Down change
// the rocking amplitude, Left/Right its period, W toggles the water
// rendering, T the mini-timeline, P asks for a screenshot, Esc or closing
// the window quits. The left mouse button drags a large particle (pressed
// on one) or stirs with a disk that pushes particles and bodies (pressed
// anywhere else). The panel (wavemachine_panel.h) calls the same setters.
class Controls {
 public:
  explicit Controls(Demo& demo);
  // One event. `view` is this frame's; `pixels_per_point` the renderer's
  // pixels per window point (high DPI), in x and y.
  void handle(const SDL_Event& e, const View& view, std::array<float, 2> pixels_per_point);
  // Once a frame, after the events: eases the amplitude a step towards its
  // target (so the tank never jumps) and, unless paused, advances the
  // simulation: by options.steps_per_frame steps where given, else by the
  // wall time since the last frame (at most kMaxFrameLag), stopping when
  // budget_s of wall time is spent. Returns the amplitude before easing.
  float advance_frame(double wall_elapsed_s, double budget_s);

  bool quit() const { return quit_; }
  bool paused() const { return paused_; }
  void set_paused(bool paused) { paused_ = paused; }
  bool timeline() const { return timeline_; }
  void set_timeline(bool on);
  bool water() const { return water_; }
  void set_water(bool on) { water_ = on; }
  float period() const { return period_; }
  void set_period(float period);
  float target_amplitude() const { return target_amplitude_; }
  void set_target_amplitude(float degrees) { target_amplitude_ = degrees; }
  // Back to the scene as loaded (its count, rocking and materials).
  void reset();
  // Switches the execution or the memory mode, keeping the state.
  void set_mode(Mode mode);
  void set_memory(MemoryMode memory);
  // Simulated seconds per wall second over about the last second (0 paused).
  double realtime_ratio() const { return ratio_; }
  // True once after each P.
  bool take_screenshot();

 private:
  void key(SDL_Keycode key);

  Demo& demo_;
  bool paused_ = false, quit_ = false, single_ = false, timeline_ = false, screenshot_ = false, water_ = true;
  int dragged_ = -1;  // the large particle the mouse holds
  bool stirring_ = false;
  float target_amplitude_, period_;
  double ratio_ = 0.0, window_wall_ = 0.0, window_simulated_ = 0.0;  // the ratio's running window
  double owed_ = 0.0;  // simulated seconds the wall clock is ahead by, under a step
};

}  // namespace hetsim::demo
