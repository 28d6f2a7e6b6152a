// wavemachine: the WaveMachine demo (Harada, Fig. 1 and 5). A tank rocks,
// waves of small particles (blue) carry large ones (red and green).
// `wavemachine --help` lists the options.
//
// In a window: the keys and the mouse of wavemachine_controls.h (space
// pauses, S steps a frame, R resets, M and E switch the memory and execution
// modes, the arrows change the rocking, T toggles the mini-timeline, P saves
// a screenshot, the mouse drags a large particle or stirs; Esc quits).
// Headless (no display, or --headless) it writes PNG frames to DIR and
// DIR/wavemachine.gif, an animated GIF of them.
// On SIGINT or SIGTERM either way it finishes the frame in progress, writes
// what it was asked to (the frames, the GIF, --stats) and exits with status
// 4 (apps/stop_signal.h), as hetsim run does.
#include <SDL.h>
#include <SDL_image.h>
#include <SDL_ttf.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdint>
#include <cmath>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "apps/cli_options.h"
#include "apps/output.h"
#include "apps/stop_signal.h"
#include "demos/gif_writer.h"
#include "demos/wavemachine_controls.h"
#include "demos/wavemachine_panel.h"
#include "demos/wavemachine_renderer.h"
#include "host/cl_runtime.h"
#include "host/trace.h"

using namespace hetsim;
using namespace hetsim::demo;

namespace {


// A GIF frame's time on screen, in hundredths of a second: the frames'
// simulated spacing, so the film plays in real time.
constexpr int kGifDelayCs = int(kFilmFrameSeconds * 100.0 + 0.5);
// A window frame's wall time: 30 frames/s at least; the simulation gets
// what the drawing leaves, but never less than kMinStepBudget.
constexpr double kFrameBudget = 1.0 / 40.0, kMinStepBudget = 0.004;

// "WxH", each at least 64.
std::optional<std::array<int, 2>> parse_size(const std::string& text) {
  int w = 0, h = 0;
  if (std::sscanf(text.c_str(), "%dx%d", &w, &h) != 2 || w < 64 || h < 64) return std::nullopt;
  return std::array<int, 2>{w, h};
}

// The options into `o`. Returns the exit status when there is nothing to
// run (--help, or a usage error).
std::optional<int> parse_options(int argc, char** argv, Options& o) {
  CLI::App app("The WaveMachine demo: a rocking tank of liquid (or grains) with large particles (red, green) and\n"
               "Box2D bodies, in a window, or headless as PNG frames and an animated GIF.",
               "wavemachine");
  cli::style(app);
  app.footer("In a window the simulation runs in real time where the machine allows; the panel's sliders and\n"
             "switches change the liquid, gravity, the rocking, the particle count, the material and the modes.\n"
             "Keys: space pauses, S steps one frame, R resets, M switches the memory mode, E the execution mode,\n"
             "Up/Down change the rocking amplitude, Left/Right its period, W toggles the water rendering, T the\n"
             "mini-timeline, P saves a screenshot, Esc quits. The left mouse button drags a large particle or stirs.");
  app.add_option("--scene", o.scene, "a JSON scene (docs/scenes.md); default: the fluid wave machine")
      ->type_name("FILE")
      ->capture_default_str();
  app.add_option("--count", o.count,
                 "the liquid's particle count: rescales the scene's first small fill (its spacing, the small radius "
                 "and a given dt; the same depth)")
      ->type_name("N")
      ->check(cli::whole_number(kMinDemoCount, kMaxDemoCount));
  app.add_flag("--headless", o.headless, "no window: PNG frames and DIR/wavemachine.gif (also without a display)");
  const CLI::Validator seconds_check(
      [](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        return end != text.c_str() && *end == '\0' && v >= kFilmFrameSeconds && v <= 3600.0
                   ? ""
                   : "expects simulated seconds from 0.04 to 3600, got '" + text + "'";
      },
      "");
  app.add_option("--seconds", o.seconds, "headless: simulated seconds to film, a frame every 0.04 s")
      ->type_name("S")
      ->check(seconds_check)
      ->capture_default_str();
  app.add_option("--frames", o.frames, "headless: frames to write instead (the first is the initial state)")
      ->type_name("N")
      ->check(cli::whole_number(1, 1000000));
  app.add_option("--out", o.out, "headless: the frames' folder")->type_name("DIR")->capture_default_str();
  app.add_option("--stats", o.stats,
                 "headless: a CSV line per frame: time, the tank's angle, the small particles' centre of mass")
      ->type_name("FILE");
  app.add_option("--steps-per-frame", o.steps_per_frame,
                 "simulation steps between frames (default: 0.04 s simulated headless, real time in a window)")
      ->type_name("K")
      ->check(cli::whole_number(1, 1000000));
  CLI::Option* mode = cli::add_enum(app, "--mode", o.mode,
                                    "the execution mode, as in hetsim run (default: hetero on a GPU, else cpu)");
  cli::add_enum(app, "--memory", o.memory, "the hetero mode's memory, as in hetsim run");
  const CLI::Validator size_check(
      [](std::string& text) -> std::string {
        return parse_size(text) ? "" : "expects WxH of at least 64x64, got '" + text + "'";
      },
      "");
  const auto set_size = [&o](const std::string& text) {
    const std::array<int, 2> size = *parse_size(text);  // checked
    o.width = size[0];
    o.height = size[1];
  };
  app.add_option_function<std::string>("--size", set_size, "the window's or the frames' size in pixels")
      ->type_name("WxH")
      ->check(size_check)
      ->default_str(std::to_string(o.width) + "x" + std::to_string(o.height));
  app.add_flag("--bench", o.bench, "headless: print the drawing's cost against the step's");
  const std::optional<int> status = cli::parse(app, argc, argv);
  o.mode_given = mode->count() > 0;
  return status;
}

// Without --mode: hetero where the OpenCL device is a GPU; on a CPU device
// (PoCL) the device and the pool share the same cores and the cpu mode is
// the faster (docs/performance.md), and without any device it is the one
// that runs.
void choose_mode(Options& o) {
  if (o.mode_given) return;
  std::string why;
  try {
    const DeviceInfo device = select_device("");
    o.mode = device.type == "gpu" ? Mode::hetero : Mode::cpu;
    why = "the OpenCL device, " + device.name + ", is a " + device.type;
  } catch (const std::exception& e) {
    o.mode = Mode::cpu;
    why = "no OpenCL device";
  }
  std::printf("wavemachine: mode %s (%s; --mode chooses)\n", name_of(o.mode), why.c_str());
}

// How many frames, how many steps apart: --frames and --steps-per-frame
// where given, else a frame every kFilmFrameSeconds over --seconds (and the
// initial state).
struct FilmPlan {
  int frames, steps_per_frame;
};
FilmPlan film_plan(const Options& o, float dt) {
  const int steps = o.steps_per_frame ? *o.steps_per_frame : std::max(1, int(std::lround(kFilmFrameSeconds / dt)));
  const int frames = o.frames ? *o.frames : 1 + int(std::ceil(o.seconds / (double(steps) * double(dt)) - 1e-9));
  return {frames, steps};
}

// PNG frames and the GIF to the options' folder.
int run_headless(Demo& demo) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(demo.options.out, ec);
  if (ec) {
    std::fprintf(stderr, "wavemachine: cannot create '%s': %s\n", demo.options.out.c_str(), ec.message().c_str());
    return 1;
  }
  const Options& o = demo.options;
  // --stats first: a path that cannot be written leaves no GIF behind.
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> stats(nullptr, std::fclose);
  if (!o.stats.empty()) {
    stats.reset(std::fopen(o.stats.c_str(), "w"));
    if (!stats) {
      std::fprintf(stderr, "wavemachine: cannot write --stats %s: %s\n", o.stats.c_str(), std::strerror(errno));
      return 1;
    }
    std::fprintf(stats.get(), "frame,time_s,tank_angle_deg,small_centre_x,small_centre_y\n");
  }
  std::unique_ptr<GifWriter> gif;
  try {
    gif = std::make_unique<GifWriter>(o.out + "/wavemachine.gif", o.width, o.height, kGifDelayCs);
  } catch (const std::exception& e) {  // the message names the file
    std::fprintf(stderr, "wavemachine: %s\n", e.what());
    return 1;
  }
  std::unique_ptr<SDL_Surface, void (*)(SDL_Surface*)> surface(
      SDL_CreateRGBSurfaceWithFormat(0, o.width, o.height, 32, SDL_PIXELFORMAT_RGBA32), SDL_FreeSurface);
  std::unique_ptr<SDL_Renderer, void (*)(SDL_Renderer*)> sdl_renderer(
      surface ? SDL_CreateSoftwareRenderer(surface.get()) : nullptr, SDL_DestroyRenderer);
  if (!sdl_renderer) {
    std::fprintf(stderr, "wavemachine: cannot create a software renderer: %s\n", SDL_GetError());
    return 1;
  }
  std::unique_ptr<TTF_Font, void (*)(TTF_Font*)> font(open_font(), [](TTF_Font* f) {
    if (f) TTF_CloseFont(f);
  });
  Renderer renderer(sdl_renderer.get(), font.get(), surface.get());
  const View view(demo.scene, o.width, o.height);
  const FilmPlan plan = film_plan(o, demo.sim->physics().dt);
  std::printf("wavemachine: filming %d frames, %d steps (%.3f s simulated) apart, to %s/\n", plan.frames,
              plan.steps_per_frame, plan.steps_per_frame * double(demo.sim->physics().dt), o.out.c_str());
  std::fflush(stdout);
  std::vector<double> draw_ms, particles_ms, read_ms, water_ms;
  int written = 0;
  bool gif_failed = false;
  const auto film_start = std::chrono::steady_clock::now();
  for (int frame = 0; frame < plan.frames && !stop_requested(); ++frame) {
    if (frame > 0 && !demo.advance(plan.steps_per_frame)) break;
    const auto t0 = std::chrono::steady_clock::now();
    // The film's own rates so far: frames and simulated seconds per wall second.
    const double spent = std::chrono::duration<double>(t0 - film_start).count();
    particles_ms.push_back(renderer.draw(
        *demo.sim, view,
        panel_lines(*demo.sim, o.bench ? PanelDetail::full : PanelDetail::film, spent > 0 ? frame / spent : 0.0,
                    demo.recent_step_ms(),
                    spent > 0 ? demo.sim->time() / spent : 0.0, rocking_amplitude_deg(*demo.sim),
                    rocking_period(*demo.sim))));
    draw_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    read_ms.push_back(renderer.last_read_ms());
    water_ms.push_back(renderer.last_water_ms());
    if (stats) {
      const std::array<double, 2> centre = small_centre(*demo.sim);
      std::fprintf(stats.get(), "%d,%.6f,%.4f,%.6f,%.6f\n", frame, demo.sim->time(), tank_angle_deg(*demo.sim), centre[0],
                   centre[1]);
    }
    char name[64];
    std::snprintf(name, sizeof name, "/frame_%05d.png", frame);
    if (IMG_SavePNG(surface.get(), (o.out + name).c_str()) != 0) {
      std::fprintf(stderr, "wavemachine: cannot write %s%s: %s\n", o.out.c_str(), name, IMG_GetError());
      break;
    }
    ++written;
    try {
      gif->add_frame(static_cast<const std::uint8_t*>(surface->pixels), surface->pitch);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "wavemachine: %s\n", e.what());
      gif_failed = true;
      break;
    }
    if ((frame + 1) % 10 == 0 && frame + 1 < plan.frames) {
      const double so_far = std::chrono::duration<double>(std::chrono::steady_clock::now() - film_start).count();
      std::printf("wavemachine: frame %d of %d, t = %.2f s, %.0f s so far, about %.0f s to go\n", frame + 1,
                  plan.frames, demo.sim->time(), so_far, so_far / double(frame + 1) * double(plan.frames - frame - 1));
      std::fflush(stdout);
    }
  }
  bool stats_failed = false;
  if (stats) {  // the flush, the stream's error and the close, each checked
    const bool flushed = std::fflush(stats.get()) == 0 && !std::ferror(stats.get());
    const int flush_errno = errno;
    const bool closed = std::fclose(stats.release()) == 0;
    if (!flushed || !closed) {
      std::fprintf(stderr, "wavemachine: cannot write --stats %s: %s\n", o.stats.c_str(),
                   std::strerror(flushed ? errno : flush_errno));
      stats_failed = true;
    }
  }
  std::printf("wavemachine: wrote %d frames to %s (%d steps a frame, t = %.3f s, %.1f s of wall time)\n", written,
              o.out.c_str(), plan.steps_per_frame, demo.sim->time(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - film_start).count());
  if (o.bench) {
    std::printf("wavemachine: drawing %zu particles %.3f ms a frame (of which %.3f ms reading them back, %.3f ms "
                "the water layer), the whole frame with the panel %.3f ms, a simulation step %.3f ms (medians)\n",
                demo.sim->particles().size(), percentiles(particles_ms).median, percentiles(read_ms).median,
                percentiles(water_ms).median, percentiles(draw_ms).median, percentiles(demo.step_ms).median);
  }
  if (!gif_failed) {
    try {
      gif->close();
      std::printf("wavemachine: wrote %s (%d frames)\n", gif->path().c_str(), gif->frames());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "wavemachine: %s\n", e.what());
      gif_failed = true;
    }
  }
  // Stopped by SIGINT/SIGTERM after a whole frame: the frames, the GIF and
  // --stats so far are written, and the exit status says so.
  if (gif_failed || stats_failed) return 1;
  if (stop_requested()) return kInterruptedStatus;
  return written == plan.frames ? 0 : 1;
}

// Saves the frame the renderer has drawn (before it is presented: the back
// buffer is this frame).
void save_screenshot(SDL_Renderer* sdl_renderer, int w, int h, int number) {
  SDL_Surface* shot = SDL_CreateRGBSurfaceWithFormat(0, w, h, 32, SDL_PIXELFORMAT_RGBA32);
  char name[64];
  std::snprintf(name, sizeof name, "wavemachine-screenshot-%d.png", number);
  if (shot && SDL_RenderReadPixels(sdl_renderer, nullptr, SDL_PIXELFORMAT_RGBA32, shot->pixels, shot->pitch) == 0 &&
      IMG_SavePNG(shot, name) == 0)
    std::printf("wavemachine: wrote %s\n", name);
  else
    std::fprintf(stderr, "wavemachine: cannot save %s: %s\n", name, SDL_GetError());
  if (shot) SDL_FreeSurface(shot);
}

int run_window(Demo& demo, SDL_Window* window) {
  SDL_Renderer* sdl_renderer = SDL_CreateRenderer(window, -1, SDL_RENDERER_PRESENTVSYNC);
  if (!sdl_renderer) sdl_renderer = SDL_CreateRenderer(window, -1, SDL_RENDERER_SOFTWARE);
  if (!sdl_renderer) {
    std::fprintf(stderr, "wavemachine: cannot create a renderer: %s\n", SDL_GetError());
    return 1;
  }
  TTF_Font* font = open_font();
  Renderer renderer(sdl_renderer, font);
  Controls controls(demo);
  std::unique_ptr<Panel> panel;  // without it, the text panel
  try {
    panel = std::make_unique<Panel>(window, sdl_renderer);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wavemachine: %s: the text panel instead\n", e.what());
  }
  int screenshots = 0;
  std::vector<Span> last_spans;
  auto last = std::chrono::steady_clock::now();
  double fps = 0.0, other_s = 0.0;  // the last frame's wall time besides the simulation's
  while (!controls.quit() && !stop_requested()) {
    int w = 0, h = 0;
    SDL_GetRendererOutputSize(sdl_renderer, &w, &h);
    const View view(demo.scene, w, h);
    for (SDL_Event e; SDL_PollEvent(&e);) {
      if (panel && panel->handle(e)) continue;  // the panel's: over it or typing into it
      // The window's points may not be the renderer's pixels (high DPI).
      int window_w = 0, window_h = 0;
      SDL_GetWindowSize(window, &window_w, &window_h);
      controls.handle(e, view,
                      {window_w > 0 ? float(w) / float(window_w) : 1.0f, window_h > 0 ? float(h) / float(window_h) : 1.0f});
    }
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - last).count();
    last = now;
    fps = 0.9 * fps + 0.1 * (elapsed > 0 ? 1.0 / elapsed : 0.0);
    // The simulation gets what the frame budget leaves after the drawing.
    const float amplitude = controls.advance_frame(elapsed, std::max(kMinStepBudget, kFrameBudget - other_s));
    const auto drawn = std::chrono::steady_clock::now();
    renderer.set_water(controls.water());
    // The ImGui panel shows the figures of the text panel (kept for headless frames).
    renderer.draw(*demo.sim, view,
                  panel ? std::vector<std::string>{}
                        : panel_lines(*demo.sim, PanelDetail::full, fps, demo.recent_step_ms(), controls.realtime_ratio(), amplitude,
                                      controls.period()));
    if (controls.timeline()) {
      std::vector<Span> spans = Trace::instance().collect();
      if (!spans.empty()) {  // keep the last step's (kept while paused)
        last_spans.clear();
        for (const Span& s : spans)
          if (s.end_ns > demo.last_step_start_ns && s.start_ns < demo.last_step_end_ns) last_spans.push_back(s);
      }
      renderer.draw_timeline(last_spans, Trace::instance().tracks(), demo.last_step_start_ns, demo.last_step_end_ns, view);
    }
    if (panel) panel->draw(demo, controls, fps);
    if (controls.take_screenshot()) save_screenshot(sdl_renderer, w, h, ++screenshots);
    // The drawing's time, not the wait for the display's refresh in the present.
    other_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - drawn).count();
    SDL_RenderPresent(sdl_renderer);
  }
  panel.reset();  // before its renderer
  if (font) TTF_CloseFont(font);
  SDL_DestroyRenderer(sdl_renderer);
  return stop_requested() ? kInterruptedStatus : 0;
}

}  // namespace

int main(int argc, char** argv) {
  Demo demo;
  if (const std::optional<int> status = parse_options(argc, argv, demo.options)) return *status;
  install_stop_handlers();  // SIGINT/SIGTERM: finish the frame, write, exit 4
  try {
    choose_mode(demo.options);
    demo.scene = load_demo_scene(demo.options.scene, demo.options.count);
    demo.start(demo.scene);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wavemachine: error: %s\n", e.what());
    return 1;
  }
  const bool has_display = std::getenv("DISPLAY") || std::getenv("WAYLAND_DISPLAY");
  if (!demo.options.headless && !has_display) {
    std::fprintf(stderr, "wavemachine: no display (DISPLAY and WAYLAND_DISPLAY are unset): running headless, "
                         "writing frames to %s/\n", demo.options.out.c_str());
    demo.options.headless = true;
  }
  if (demo.options.headless) SDL_SetHint(SDL_HINT_VIDEODRIVER, "dummy");
  if (SDL_Init(demo.options.headless ? 0 : SDL_INIT_VIDEO) != 0 || TTF_Init() != 0) {
    std::fprintf(stderr, "wavemachine: SDL could not start: %s\n", SDL_GetError());
    return 1;
  }
  int status = 0;
  if (demo.options.headless) {
    status = run_headless(demo);
  } else if (SDL_Window* window = SDL_CreateWindow("Hetsim wave machine", SDL_WINDOWPOS_CENTERED, SDL_WINDOWPOS_CENTERED,
                                                   demo.options.width, demo.options.height,
                                                   SDL_WINDOW_RESIZABLE | SDL_WINDOW_ALLOW_HIGHDPI)) {
    status = run_window(demo, window);
    SDL_DestroyWindow(window);
  } else {
    std::fprintf(stderr, "wavemachine: cannot open a window (%s): running headless\n", SDL_GetError());
    status = run_headless(demo);
  }
  demo.sim.reset();
  TTF_Quit();
  SDL_Quit();
  return status;
}
