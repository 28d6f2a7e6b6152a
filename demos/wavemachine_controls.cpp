// The wave machine's state and controls (see wavemachine_controls.h).
#include "demos/wavemachine_controls.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "apps/output.h"
#include "host/errors.h"
#include "host/trace.h"

namespace hetsim::demo {

void Demo::start(const Scene& from) {
  sim = std::make_unique<Simulation>(from, SimulationOptions{options.mode, "", 0, options.memory == MemoryMode::shared});
}

bool Demo::advance() {
  for (int k = 0; k < options.steps_per_frame; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    last_step_start_ns = trace_now_ns();
    try {
      sim->step();
      last_step_end_ns = trace_now_ns();
    } catch (const BlowUpError& e) {
      std::fprintf(stderr, "wavemachine: %s\n", e.what());
      return false;
    }
    step_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return true;
}

double Demo::recent_step_ms() const {
  if (step_ms.empty()) return 0.0;
  return percentiles(std::vector<double>(step_ms.end() - std::min<std::ptrdiff_t>(std::ptrdiff_t(step_ms.size()), 200), step_ms.end())).median;
}

float rocking_amplitude_deg(const Simulation& sim) {
  const auto& walls = sim.scene().walls;
  return walls.empty() || !walls[0].motion ? 0.0f : walls[0].motion->rotation_amplitude * 57.29578f;
}

float rocking_period(const Simulation& sim) {
  const auto& walls = sim.scene().walls;
  return walls.empty() || !walls[0].motion ? 0.0f : walls[0].motion->period;
}

void set_rocking(Simulation& sim, float amplitude_deg, float period) {
  const auto& walls = sim.scene().walls;
  if (walls.empty() || !walls[0].motion || period <= 0.0f) return;
  WallMotion m = *walls[0].motion;
  const double t = sim.time();
  if (m.period > 0.0f) m.phase = float(std::fmod(2.0 * M_PI * t / m.period + m.phase - 2.0 * M_PI * t / period, 2.0 * M_PI));
  m.period = period;
  m.rotation_amplitude = amplitude_deg / 57.29578f;
  sim.set_wall_motion(0, m);
}

Controls::Controls(Demo& demo)
    : demo_(demo), target_amplitude_(rocking_amplitude_deg(*demo.sim)), period_(rocking_period(*demo.sim)) {}

void Controls::handle(const SDL_Event& e, const View& view, std::array<float, 2> pixels_per_point) {
  if (e.type == SDL_QUIT) quit_ = true;
  auto world = [&](int px, int py) {
    return std::array<float, 2>{view.wx(float(px) * pixels_per_point[0]), view.wy(float(py) * pixels_per_point[1])};
  };
  Simulation& sim = *demo_.sim;
  if (e.type == SDL_MOUSEBUTTONDOWN && e.button.button == SDL_BUTTON_LEFT) {
    const std::array<float, 2> at = world(e.button.x, e.button.y);
    dragged_ = sim.large_particle_at(at, 4.0f / view.scale);
    if (dragged_ >= 0) {
      sim.drag_large(dragged_, at);
    } else {
      stirring_ = true;
      sim.set_pointer(at, kStirRadius);
    }
  } else if (e.type == SDL_MOUSEMOTION && (dragged_ >= 0 || stirring_)) {
    const std::array<float, 2> at = world(e.motion.x, e.motion.y);
    if (dragged_ >= 0) sim.drag_large(dragged_, at);
    else sim.set_pointer(at, kStirRadius);
  } else if (e.type == SDL_MOUSEBUTTONUP && e.button.button == SDL_BUTTON_LEFT) {
    sim.drag_large(-1, std::nullopt);
    sim.set_pointer(std::nullopt, kStirRadius);
    dragged_ = -1;
    stirring_ = false;
  }
  if (e.type == SDL_KEYDOWN) key(e.key.keysym.sym);
}

void Controls::key(SDL_Keycode key) {
  switch (key) {
    case SDLK_ESCAPE: quit_ = true; break;
    case SDLK_SPACE: paused_ = !paused_; break;
    case SDLK_s: single_ = true; break;
    case SDLK_r:
      demo_.start(demo_.scene);
      dragged_ = -1;
      stirring_ = false;
      target_amplitude_ = rocking_amplitude_deg(*demo_.sim);
      period_ = rocking_period(*demo_.sim);
      break;
    case SDLK_m:
      demo_.options.memory = demo_.options.memory == MemoryMode::shared ? MemoryMode::copy : MemoryMode::shared;
      demo_.start(demo_.sim->scene_now());
      break;
    case SDLK_e: {
      const Mode order[] = {Mode::hetero, Mode::gpu, Mode::cpu, Mode::reference};
      int k = 0;
      while (order[k] != demo_.options.mode) ++k;
      demo_.options.mode = order[(k + 1) % 4];
      demo_.start(demo_.sim->scene_now());
      break;
    }
    case SDLK_p: screenshot_ = true; break;
    case SDLK_t:
      // The queue times its commands only when tracing is on as it is made: restart.
      timeline_ = !timeline_;
      Trace::instance().set_enabled(timeline_);
      Trace::instance().collect();
      demo_.start(demo_.sim->scene_now());
      break;
    case SDLK_UP: target_amplitude_ = std::min(45.0f, target_amplitude_ + 1.0f); break;
    case SDLK_DOWN: target_amplitude_ = std::max(0.0f, target_amplitude_ - 1.0f); break;
    case SDLK_RIGHT:
      period_ = std::min(20.0f, period_ + 0.5f);
      set_rocking(*demo_.sim, rocking_amplitude_deg(*demo_.sim), period_);
      break;
    case SDLK_LEFT:
      period_ = std::max(1.0f, period_ - 0.5f);
      set_rocking(*demo_.sim, rocking_amplitude_deg(*demo_.sim), period_);
      break;
    default: break;
  }
}

float Controls::advance_frame() {
  const float amplitude = rocking_amplitude_deg(*demo_.sim);
  if (std::abs(amplitude - target_amplitude_) > 1e-3f)
    set_rocking(*demo_.sim, amplitude + std::clamp(target_amplitude_ - amplitude, -0.02f, 0.02f), period_);
  if ((!paused_ || single_) && !demo_.advance()) paused_ = true;
  single_ = false;
  return amplitude;
}

bool Controls::take_screenshot() {
  const bool wanted = screenshot_;
  screenshot_ = false;
  return wanted;
}

}  // namespace hetsim::demo
