// The window's live parameter panel (see wavemachine_panel.h).
#include "demos/wavemachine_panel.h"

#include <imgui.h>
#include <imgui_impl_sdl.h>
#include <imgui_impl_sdlrenderer.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <stdexcept>

#include "demos/wavemachine_renderer.h"
#include "demos/wavemachine_scene_edits.h"
#include "host/fluid_sph.h"
#include "host/step_profile.h"

namespace hetsim::demo {
namespace {

constexpr float kPanelWidth = 310.0f, kMargin = 8.0f;
const ImVec4 kRed(1.0f, 0.35f, 0.3f, 1.0f), kGreen(0.45f, 0.9f, 0.45f, 1.0f), kGrey(0.7f, 0.7f, 0.7f, 1.0f);

std::string format(const char* fmt, double value) {
  char text[64];
  std::snprintf(text, sizeof text, fmt, value);
  return text;
}

// Text in a colour, wrapped at the panel's edge.
void wrapped(const ImVec4& colour, const std::string& text) {
  ImGui::PushStyleColor(ImGuiCol_Text, colour);
  ImGui::PushTextWrapPos(0.0f);
  ImGui::TextUnformatted(text.c_str());
  ImGui::PopTextWrapPos();
  ImGui::PopStyleColor();
}

// The sph constants the running simulation derived (k, k_near where the
// scene leaves them out), or none when it cannot say.
std::optional<SphConstants> running_sph(const Simulation& sim) {
  if (!sim.scene().fluid || sim.scene().fluid->solver != FluidSolver::sph) return std::nullopt;
  try {
    return sph_constants(sim.scene());
  } catch (const std::exception&) {  // it started, so this does not happen; show nothing rather than guess
    return std::nullopt;
  }
}

}  // namespace

Panel::Panel(SDL_Window* window, SDL_Renderer* renderer) {
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;  // no imgui.ini in the working directory
  ImGui::StyleColorsDark();
  // The renderer's font, a little larger than ImGui's own 13 px bitmap one.
  for (const char* path : kDejaVuSansPaths)
    if (std::filesystem::exists(path) && io.Fonts->AddFontFromFileTTF(path, 14.0f)) break;
  const bool platform = ImGui_ImplSDL2_InitForSDLRenderer(window);
  if (!platform || !ImGui_ImplSDLRenderer_Init(renderer)) {
    if (platform) ImGui_ImplSDL2_Shutdown();
    ImGui::DestroyContext();
    throw std::runtime_error("the parameter panel (Dear ImGui) cannot start over this SDL window and renderer");
  }
}

Panel::~Panel() {
  ImGui_ImplSDLRenderer_Shutdown();
  ImGui_ImplSDL2_Shutdown();
  ImGui::DestroyContext();
}

bool Panel::handle(const SDL_Event& e) {
  ImGui_ImplSDL2_ProcessEvent(&e);
  const ImGuiIO& io = ImGui::GetIO();
  switch (e.type) {
    case SDL_MOUSEMOTION:
    case SDL_MOUSEBUTTONDOWN:
    case SDL_MOUSEBUTTONUP:
    case SDL_MOUSEWHEEL: return io.WantCaptureMouse;
    case SDL_KEYDOWN:
    case SDL_KEYUP:
    case SDL_TEXTINPUT: return io.WantCaptureKeyboard;
    default: return false;
  }
}

bool Panel::slider(const char* label, Held& held, float now, float lo, float hi, const char* fmt, bool log) {
  if (!held.active) held.value = now;
  ImGui::SliderFloat(label, &held.value, lo, hi, fmt, log ? ImGuiSliderFlags_Logarithmic : ImGuiSliderFlags_None);
  held.active = ImGui::IsItemActive();
  return ImGui::IsItemDeactivatedAfterEdit();
}

void Panel::restart(Demo& demo, const std::string& what, const std::function<void(Scene&)>& change) {
  const double t = demo.sim->time();
  const bool done = demo.restart_with(what, [&](Scene& scene) {
    change(scene);
    choose_dt(scene, demo.scene);
  });
  applied_ = done ? what + ": restarted from t = " + format("%.2f s", t) : "";
}

void Panel::note_dropped(const Dropped& dropped) {
  // The note stays while they are out (a switch back to pbf leaves them out).
  if (dropped.large || dropped.bodies)
    dropped_note_ = "sph holds the liquid only: the switch took out " + std::to_string(dropped.large) +
                    " large particles and " + std::to_string(dropped.bodies) + " bodies (R or a reset brings them back)";
}

void Panel::status(Demo& demo, const Controls& controls, double fps) {
  Simulation& sim = *demo.sim;
  const Scene& scene = sim.scene();
  ImGui::Text("%s mode, %s memory", name_of(demo.options.mode), name_of(demo.options.memory));
  ImGui::Text("%zu %s, %zu large, %zu bodies", scene.small.size(), scene.fluid ? "liquid" : "grains",
              scene.large.size(), scene.bodies.size());
  ImGui::Text("t = %.2f s   %.2f x real time%s", sim.time(), controls.realtime_ratio(),
              controls.paused() ? " (paused)" : "");
  ImGui::Text("%.0f frames/s   step %.2f ms   dt %.3f ms", fps, demo.recent_step_ms(), 1e3 * sim.physics().dt);
  // The last change, refused (red) or applied (green); a line kept for it
  // either way, so the widgets below stay put.
  if (!demo.message.empty()) wrapped(kRed, demo.message);
  else if (!applied_.empty()) wrapped(kGreen, applied_);
  else wrapped(kGrey, "a change restarts from the current state");
  if (ImGui::TreeNode("Step phases (ms)")) {
    wrapped(kGrey, sim.description());
    const StepProfile& profile = sim.last_profile();
    for (const auto& [phase, name] : EnumNames<Phase>::table)
      if (phase != Phase::step && profile[phase] != 0.0) ImGui::Text("%-22s %7.2f", name, profile[phase]);
    ImGui::TreePop();
  }
}

void Panel::liquid(Demo& demo) {
  // Copies: a restart replaces the simulation and its scene.
  const SmallMaterial material_now = small_material(demo.sim->scene());
  const std::optional<FluidMaterial> fluid_now = demo.sim->scene().fluid;
  int material = int(material_now);
  ImGui::TextUnformatted("material");
  ImGui::SameLine();
  bool material_changed = ImGui::RadioButton("fluid", &material, int(SmallMaterial::fluid));
  ImGui::SameLine();
  material_changed |= ImGui::RadioButton("granular", &material, int(SmallMaterial::granular));
  if (material_changed && material != int(material_now)) {
    Dropped dropped;
    const SmallMaterial next = SmallMaterial(material);
    restart(demo, next == SmallMaterial::fluid ? "fluid" : "granular",
            [&](Scene& s) { dropped = set_small_material(s, next, demo.scene); });
    if (!applied_.empty()) note_dropped(dropped);
    return;  // the sliders below belong to the old material
  }
  if (fluid_now) {
    const FluidMaterial& fluid = *fluid_now;
    int solver = int(fluid.solver);
    ImGui::TextUnformatted("solver  ");
    ImGui::SameLine();
    bool solver_changed = ImGui::RadioButton("pbf", &solver, int(FluidSolver::pbf));
    ImGui::SameLine();
    solver_changed |= ImGui::RadioButton("sph", &solver, int(FluidSolver::sph));
    if (solver_changed && solver != int(fluid.solver)) {
      Dropped dropped;
      const FluidSolver next = FluidSolver(solver);
      restart(demo, std::string("solver ") + fluid_solver_name(next),
              [&](Scene& s) { dropped = set_fluid_solver(s, next, demo.scene); });
      if (!applied_.empty()) note_dropped(dropped);
      return;  // the sliders below belong to the old solver
    }
    if (fluid.solver == FluidSolver::pbf) {
      if (!iterations_.active) iterations_.value = float(fluid.iterations);
      int iterations = int(iterations_.value);
      ImGui::SliderInt("iterations", &iterations, 1, 10);
      iterations_.value = float(iterations);
      iterations_.active = ImGui::IsItemActive();
      if (ImGui::IsItemDeactivatedAfterEdit())
        restart(demo, "iterations " + std::to_string(iterations),
                [iterations](Scene& s) { s.fluid->iterations = iterations; });
      if (slider("viscosity", viscosity_, fluid.viscosity, 0.0f, 1.0f, "%.3f", false))
        restart(demo, "viscosity " + format("%.3f", viscosity_.value),
                [v = viscosity_.value](Scene& s) { s.fluid->viscosity = v; });
      if (slider("relaxation", relaxation_, fluid.relaxation, 1e-4f, 0.1f, "%.4f", true))
        restart(demo, "relaxation " + format("%.4f", relaxation_.value),
                [v = relaxation_.value](Scene& s) { s.fluid->relaxation = v; });
    } else {
      const std::optional<SphConstants> derived = running_sph(*demo.sim);
      const float k = fluid.pressure_stiffness ? *fluid.pressure_stiffness : derived ? float(derived->stiffness) : 0.0f;
      const float k_near = fluid.near_pressure_stiffness ? *fluid.near_pressure_stiffness
                           : derived                      ? float(derived->near_stiffness)
                                                          : 0.0f;
      if (slider(fluid.pressure_stiffness ? "k###k" : "k (derived)###k", stiffness_, k, 100.0f, 1e5f, "%.0f", true))
        restart(demo, "pressure stiffness " + format("%.0f m^2/s^2", stiffness_.value),
                [v = stiffness_.value](Scene& s) { s.fluid->pressure_stiffness = v; });
      if (slider(fluid.near_pressure_stiffness ? "k near###k_near" : "k near (derived)###k_near", near_stiffness_, k_near, 0.0f, 5000.0f,
                 "%.1f", true))
        restart(demo, "near-pressure stiffness " + format("%.1f m^2/s^2", near_stiffness_.value),
                [v = near_stiffness_.value](Scene& s) { s.fluid->near_pressure_stiffness = v; });
      if (slider("viscosity", viscosity_, fluid.viscosity, 0.0f, 1.0f, "%.3f", false))
        restart(demo, "viscosity " + format("%.3f", viscosity_.value),
                [v = viscosity_.value](Scene& s) { s.fluid->viscosity = v; });
      if ((fluid.pressure_stiffness || fluid.near_pressure_stiffness) && ImGui::SmallButton("derive k and k near"))
        restart(demo, "derived stiffness", [](Scene& s) {
          s.fluid->pressure_stiffness.reset();
          s.fluid->near_pressure_stiffness.reset();
        });
    }
  }
  if (!fluid_now) wrapped(kGrey, "grains: the contact model of the scene's material");
  if (!dropped_note_.empty()) wrapped(kGrey, dropped_note_);
  if (slider("gravity m/s^2", gravity_, downward_gravity(demo.sim->scene()), 0.0f, 20.0f, "%.2f", false))
    restart(demo, "gravity " + format("%.2f m/s^2", gravity_.value),
            [g = gravity_.value](Scene& s) { set_downward_gravity(s, g); });
}

void Panel::rocking(Controls& controls) {
  // Live, without a restart: Controls eases the amplitude and keeps the
  // tank's angle continuous through a period change.
  if (!amplitude_.active) amplitude_.value = controls.target_amplitude();
  if (ImGui::SliderFloat("amplitude deg", &amplitude_.value, 0.0f, 45.0f, "%.1f"))
    controls.set_target_amplitude(amplitude_.value);
  amplitude_.active = ImGui::IsItemActive();
  if (!period_.active) period_.value = controls.period();
  if (ImGui::SliderFloat("period s", &period_.value, 1.0f, 20.0f, "%.1f")) controls.set_period(period_.value);
  period_.active = ImGui::IsItemActive();
}

void Panel::particles_and_modes(Demo& demo, Controls& controls) {
  const int small = int(demo.scene.small.size());
  if (count_choice_ == 0) count_choice_ = std::clamp(small, kMinDemoCount, kPanelMaxCount);
  ImGui::SliderInt("liquid count", &count_choice_, kMinDemoCount, kPanelMaxCount, "%d", ImGuiSliderFlags_Logarithmic);
  if (ImGui::Button(("Reset with " + std::to_string(count_choice_) + " particles").c_str())) {
    if (demo.reset_count(count_choice_)) {
      // Reloaded: the rocking is the file's again, as after R.
      controls.set_target_amplitude(rocking_amplitude_deg(*demo.sim));
      controls.set_period(rocking_period(*demo.sim));
      applied_ = "reloaded with " + std::to_string(count_choice_) + " liquid particles";
      dropped_note_.clear();
    }
  }
  ImGui::SameLine();
  if (ImGui::Button("Reset (R)")) {
    controls.reset();
    applied_ = "reset to the scene as loaded";
    dropped_note_.clear();
  }

  constexpr float kRadioGap = 6.0f;
  ImGui::TextUnformatted("mode");
  for (const Mode mode : {Mode::hetero, Mode::gpu, Mode::cpu, Mode::reference}) {
    ImGui::SameLine(0.0f, kRadioGap);
    if (ImGui::RadioButton(name_of(mode), demo.options.mode == mode) && demo.options.mode != mode) {
      controls.set_mode(mode);
      applied_ = demo.message.empty() ? std::string("mode ") + name_of(mode) : "";
    }
  }
  ImGui::BeginDisabled(demo.options.mode != Mode::hetero);  // only the hetero mode shares or copies
  ImGui::TextUnformatted("memory");
  for (const MemoryMode memory : {MemoryMode::shared, MemoryMode::copy}) {
    ImGui::SameLine(0.0f, kRadioGap);
    if (ImGui::RadioButton(name_of(memory), demo.options.memory == memory) && demo.options.memory != memory) {
      controls.set_memory(memory);
      applied_ = demo.message.empty() ? std::string("memory ") + name_of(memory) : "";
    }
  }
  ImGui::EndDisabled();

  bool paused = controls.paused(), water = controls.water(), timeline = controls.timeline();
  if (ImGui::Checkbox("pause", &paused)) controls.set_paused(paused);
  ImGui::SameLine();
  if (ImGui::Checkbox("water", &water)) controls.set_water(water);
  ImGui::SameLine();
  if (ImGui::Checkbox("timeline", &timeline)) controls.set_timeline(timeline);
}

void Panel::draw(Demo& demo, Controls& controls, double fps) {
  ImGui_ImplSDLRenderer_NewFrame();
  ImGui_ImplSDL2_NewFrame();
  ImGui::NewFrame();
  const ImGuiIO& io = ImGui::GetIO();
  ImGui::SetNextWindowPos(ImVec2(io.DisplaySize.x - kMargin, kMargin), ImGuiCond_Always, ImVec2(1.0f, 0.0f));
  ImGui::SetNextWindowSize(ImVec2(kPanelWidth, 0.0f), ImGuiCond_Always);
  ImGui::SetNextWindowBgAlpha(0.8f);
  if (ImGui::Begin("Wave machine", nullptr, ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize)) {
    ImGui::PushItemWidth(kPanelWidth * 0.5f);
    status(demo, controls, fps);
    if (ImGui::CollapsingHeader("Liquid and gravity", ImGuiTreeNodeFlags_DefaultOpen)) liquid(demo);
    if (ImGui::CollapsingHeader("Rocking", ImGuiTreeNodeFlags_DefaultOpen)) rocking(controls);
    // Closed at first, so that the panel leaves the tank's right end free.
    if (ImGui::CollapsingHeader("Particles, modes, view"))
      particles_and_modes(demo, controls);
    ImGui::PopItemWidth();
  }
  ImGui::End();
  ImGui::Render();
  ImGui_ImplSDLRenderer_RenderDrawData(ImGui::GetDrawData());
}

}  // namespace hetsim::demo
