// The wave machine's state and controls (see wavemachine_controls.h).
#include "demos/wavemachine_controls.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "apps/output.h"
#include "host/errors.h"
#include "host/physics.h"
#include "host/trace.h"

namespace hetsim::demo {

Scene load_demo_scene(const std::string& path, std::optional<int> count) {
  const std::string text = read_scene_file(path);
  Scene scene = parse_scene(text, path);  // the file's own errors first
  if (!count) return scene;
  if (*count < kMinDemoCount || *count > kMaxDemoCount)
    throw SceneError(path, "--count", std::to_string(*count),
                     "the liquid's count must be in [" + std::to_string(kMinDemoCount) + ", " +
                         std::to_string(kMaxDemoCount) + "]");
  nlohmann::json json = nlohmann::json::parse(text);
  nlohmann::json* fill = nullptr;
  if (json.contains("small") && json["small"].contains("fills") && !json["small"]["fills"].empty())
    fill = &json["small"]["fills"][0];
  if (!fill || !fill->contains("count") || !fill->contains("spacing"))
    throw SceneError(path, "small.fills[0]", "",
                     "--count rescales the scene's first small fill, which must give \"count\" and \"spacing\"");
  const double scale = std::sqrt((*fill)["count"].get<double>() / double(*count));
  (*fill)["count"] = *count;
  (*fill)["spacing"] = (*fill)["spacing"].get<double>() * scale;
  json["small"]["radius"] = json["small"]["radius"].get<double>() * scale;
  if (json.contains("dt")) json["dt"] = json["dt"].get<double>() * scale;
  return parse_scene(json.dump(), path);
}

void Demo::start(const Scene& from) {
  sim = std::make_unique<Simulation>(from, SimulationOptions{options.mode, "", 0, options.memory == MemoryMode::shared});
}

bool Demo::advance(int steps) {
  for (int k = 0; k < steps; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    last_step_start_ns = trace_now_ns();
    try {
      sim->step();
      last_step_end_ns = trace_now_ns();
    } catch (const BlowUpError& e) {
      std::fprintf(stderr, "wavemachine: %s\n", e.what());
      message = e.what();
      return false;
    }
    step_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return true;
}

bool Demo::advance_for(double& owed_s, double budget_s) {
  const auto start = std::chrono::steady_clock::now();
  const double dt = double(sim->physics().dt);
  for (int taken = 0; owed_s >= dt; ++taken) {
    // No step that the budget would not hold, judged by the last one's time
    // (but one a call, or a slow step would never come).
    const double spent = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (taken > 0 && spent + step_ms.back() * 1e-3 > budget_s) break;
    if (!advance(1)) return false;
    owed_s -= dt;
  }
  return true;
}

bool Demo::start_or_refuse(const std::string& what, const Scene& next) {
  try {
    start(next);
    message.clear();
    return true;
  } catch (const std::exception& e) {  // the scene refused it: keep the running simulation
    message = what + ": " + e.what();
    std::fprintf(stderr, "wavemachine: %s\n", message.c_str());
    return false;
  }
}

bool Demo::restart_with(const std::string& what, const std::function<void(Scene&)>& changed) {
  Scene next = sim->scene_now();
  changed(next);
  return start_or_refuse(what, next);
}

bool Demo::reset_count(int count) {
  const std::string what = "particle count " + std::to_string(count);
  Scene fresh;
  try {
    fresh = load_demo_scene(options.scene, count);
  } catch (const std::exception& e) {
    message = what + ": " + e.what();
    std::fprintf(stderr, "wavemachine: %s\n", message.c_str());
    return false;
  }
  if (!start_or_refuse(what, fresh)) return false;
  scene = std::move(fresh);
  options.count = count;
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

double tank_angle_deg(const Simulation& sim) {
  const auto& walls = sim.scene().walls;
  return walls.empty() ? 0.0 : wall_pose(walls[0], sim.time()).angle * (180.0 / M_PI);
}

std::array<double, 2> small_centre(Simulation& sim) {
  double x = 0.0, y = 0.0;
  std::size_t n = 0;
  for (const ParticleRecord& p : sim.particles()) {
    if (p.group != Group::small) continue;
    x += double(p.x);
    y += double(p.y);
    ++n;
  }
  return n ? std::array<double, 2>{x / double(n), y / double(n)} : std::array<double, 2>{0.0, 0.0};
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

void Controls::reset() {
  if (!demo_.start_or_refuse("reset", demo_.scene)) return;  // the running simulation stays
  dragged_ = -1;
  stirring_ = false;
  owed_ = 0.0;
  target_amplitude_ = rocking_amplitude_deg(*demo_.sim);
  period_ = rocking_period(*demo_.sim);
}

void Controls::set_mode(Mode mode) {
  const Mode before = demo_.options.mode;
  demo_.options.mode = mode;
  if (!demo_.restart_with(std::string("mode ") + name_of(mode), [](Scene&) {}))
    demo_.options.mode = before;
}

void Controls::set_memory(MemoryMode memory) {
  const MemoryMode before = demo_.options.memory;
  demo_.options.memory = memory;
  if (!demo_.restart_with(std::string("memory ") + name_of(memory), [](Scene&) {}))
    demo_.options.memory = before;
}

void Controls::set_timeline(bool on) {
  // The queue times its commands only when tracing is on as it is made: restart.
  Trace::instance().set_enabled(on);
  Trace::instance().collect();
  if (demo_.restart_with("timeline", [](Scene&) {})) timeline_ = on;
  else Trace::instance().set_enabled(timeline_);
}

void Controls::set_period(float period) {
  period_ = period;
  set_rocking(*demo_.sim, rocking_amplitude_deg(*demo_.sim), period_);
}

void Controls::key(SDL_Keycode key) {
  switch (key) {
    case SDLK_ESCAPE: quit_ = true; break;
    case SDLK_SPACE: paused_ = !paused_; break;
    case SDLK_s: single_ = true; break;
    case SDLK_r: reset(); break;
    case SDLK_m: set_memory(demo_.options.memory == MemoryMode::shared ? MemoryMode::copy : MemoryMode::shared); break;
    case SDLK_e: {
      const Mode order[] = {Mode::hetero, Mode::gpu, Mode::cpu, Mode::reference};
      int k = 0;
      while (order[k] != demo_.options.mode) ++k;
      set_mode(order[(k + 1) % 4]);
      break;
    }
    case SDLK_p: screenshot_ = true; break;
    case SDLK_t: set_timeline(!timeline_); break;
    case SDLK_w: water_ = !water_; break;
    case SDLK_UP: target_amplitude_ = std::min(45.0f, target_amplitude_ + 1.0f); break;
    case SDLK_DOWN: target_amplitude_ = std::max(0.0f, target_amplitude_ - 1.0f); break;
    case SDLK_RIGHT: set_period(std::min(20.0f, period_ + 0.5f)); break;
    case SDLK_LEFT: set_period(std::max(1.0f, period_ - 0.5f)); break;
    default: break;
  }
}

float Controls::advance_frame(double wall_elapsed_s, double budget_s) {
  const float amplitude = rocking_amplitude_deg(*demo_.sim);
  if (std::abs(amplitude - target_amplitude_) > 1e-3f)
    set_rocking(*demo_.sim, amplitude + std::clamp(target_amplitude_ - amplitude, -0.02f, 0.02f), period_);
  const double before = demo_.sim->time();
  bool ok = true;
  const std::optional<int> fixed = demo_.options.steps_per_frame;
  if (single_) {
    double frame = kFilmFrameSeconds;
    ok = fixed ? demo_.advance(*fixed) : demo_.advance_for(frame, 1e9);
  } else if (!paused_) {
    if (fixed) {
      ok = demo_.advance(*fixed);
    } else {
      // The wall time since the last frame is owed; what is left under a
      // step carries over, what the budget could not take is dropped (a
      // slow machine runs slower than real time, it does not catch up).
      owed_ += std::min(wall_elapsed_s, kMaxFrameLag);
      ok = demo_.advance_for(owed_, budget_s);
      if (owed_ >= double(demo_.sim->physics().dt)) owed_ = 0.0;
    }
  }
  if (paused_ || !ok) owed_ = 0.0;
  if (!ok) paused_ = true;
  single_ = false;
  // The ratio over a window of about a second, restarted when it is full.
  window_wall_ += wall_elapsed_s;
  window_simulated_ += std::max(0.0, demo_.sim->time() - before);
  if (window_wall_ >= 1.0 || paused_) {
    ratio_ = paused_ || window_wall_ <= 0.0 ? 0.0 : window_simulated_ / window_wall_;
    window_wall_ = window_simulated_ = 0.0;
  }
  return amplitude;
}

bool Controls::take_screenshot() {
  const bool wanted = screenshot_;
  screenshot_ = false;
  return wanted;
}

}  // namespace hetsim::demo
