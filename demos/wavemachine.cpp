// wavemachine: the WaveMachine demo (Harada, Fig. 1 and 5). A tank rocks,
// waves of small particles (blue) carry large ones (red and green).
//
//   wavemachine [--scene FILE] [--headless] [--frames N] [--out DIR]
//               [--steps-per-frame K] [--mode M] [--memory shared|copy]
//               [--size WxH] [--bench]
//
// In a window: space pauses, S steps one frame, R resets, M switches the
// memory mode, E cycles the execution mode, Up/Down change the rocking
// amplitude, Left/Right its period, T toggles the live mini-timeline, P saves
// a screenshot, Esc or closing the window quits. The left mouse button drags a large particle
// (press on one) or stirs the fluid with a disk that pushes particles and
// bodies (press anywhere else).
// Headless (no display, or --headless) it writes PNG frames to DIR, and an
// animated GIF where ImageMagick is installed.
#include <SDL.h>
#include <SDL_image.h>
#include <SDL_ttf.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "host/errors.h"
#include "apps/output.h"
#include "hetsim/simulation.h"
#include "host/trace.h"

using namespace hetsim;

namespace {

std::atomic<bool> g_interrupted{false};
extern "C" void on_sigint(int) { g_interrupted = true; }

struct Options {
  std::string scene = std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine.json";
  bool headless = false;
  int frames = 120;
  int steps_per_frame = 40;
  std::string out = "wavemachine-frames";
  Mode mode = Mode::hetero;
  bool shared = true;
  int width = 1280, height = 720;
  bool bench = false;
};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "wavemachine: %s\nusage: wavemachine [--scene FILE] [--headless] [--frames N] [--out DIR]\n"
               "                   [--steps-per-frame K] [--mode hetero|gpu|cpu|reference] [--memory shared|copy]\n"
               "                   [--size WxH] [--bench]\n",
               why.c_str());
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    auto count = [&]() {
      const std::string v = value();
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end || n < 1) usage(a + " expects a whole number >= 1, got '" + v + "'");
      return int(n);
    };
    if (a == "--scene") o.scene = value();
    else if (a == "--headless") o.headless = true;
    else if (a == "--frames") o.frames = count();
    else if (a == "--steps-per-frame") o.steps_per_frame = count();
    else if (a == "--out") o.out = value();
    else if (a == "--bench") o.bench = true;
    else if (a == "--mode") {
      try {
        o.mode = parse_mode(value());
      } catch (const Error& e) {
        usage(e.what());
      }
    } else if (a == "--memory") {
      const std::string m = value();
      if (m != "shared" && m != "copy") usage("--memory expects shared or copy, got '" + m + "'");
      o.shared = m == "shared";
    } else if (a == "--size") {
      const std::string v = value();
      if (std::sscanf(v.c_str(), "%dx%d", &o.width, &o.height) != 2 || o.width < 64 || o.height < 64)
        usage("--size expects WxH of at least 64x64, got '" + v + "'");
    } else usage("unknown option '" + a + "'");
  }
  return o;
}

// World-to-pixel mapping: the scene's domain fitted into the picture.
struct View {
  float scale, cx, cy, width, height;
  View(const Scene& scene, int w, int h) : width(float(w)), height(float(h)) {
    const float dw = scene.domain_max[0] - scene.domain_min[0], dh = scene.domain_max[1] - scene.domain_min[1];
    // The tank's reach, not the whole square domain: the domain's width
    // against the window's width, its middle third in height.
    scale = std::min(float(w) / dw, float(h) / (dh * 0.62f));
    cx = 0.5f * (scene.domain_min[0] + scene.domain_max[0]);
    cy = 0.5f * (scene.domain_min[1] + scene.domain_max[1]);
  }
  float x(float wx) const { return 0.5f * width + (wx - cx) * scale; }
  float y(float wy) const { return 0.5f * height - (wy - cy) * scale; }
  float wx(float px) const { return (px - 0.5f * width) / scale + cx; }
  float wy(float py) const { return (0.5f * height - py) / scale + cy; }
};

// The mouse's stirring disk, in metres.
constexpr float kStirRadius = 0.06f;

// Draws the particles into a pixel buffer (a splat per disk: 50,000 small
// particles a frame cost far less than a step), then the walls and the
// panel with SDL on top.
class Renderer {
 public:
  // target: headless, the surface the software renderer draws on; the
  // particles then go straight into its pixels. Otherwise into a streaming
  // texture.
  Renderer(SDL_Renderer* renderer, TTF_Font* font, SDL_Surface* target = nullptr)
      : renderer_(renderer), font_(font), target_(target) {}

  // Returns the ms spent on the particles (splat, upload, copy).
  double draw(Simulation& sim, const View& view, const std::vector<std::string>& panel) {
    const auto start = std::chrono::steady_clock::now();
    const int w = int(view.width), h = int(view.height);
    std::uint32_t* pixels = nullptr;
    int pitch = 0;  // in pixels
    if (target_) {
      SDL_LockSurface(target_);
      pixels = static_cast<std::uint32_t*>(target_->pixels);
      pitch = target_->pitch / 4;
    } else {
      if (!texture_ || texture_w_ != w || texture_h_ != h) {
        if (texture_) SDL_DestroyTexture(texture_);
        texture_ = SDL_CreateTexture(renderer_, SDL_PIXELFORMAT_ABGR8888, SDL_TEXTUREACCESS_STREAMING, w, h);
        texture_w_ = w;
        texture_h_ = h;
      }
      void* locked = nullptr;
      SDL_LockTexture(texture_, nullptr, &locked, &pitch);
      pixels = static_cast<std::uint32_t*>(locked);
      pitch /= 4;
    }
    for (int y = 0; y < h; ++y) std::fill(pixels + std::size_t(y) * std::size_t(pitch), pixels + std::size_t(y) * std::size_t(pitch) + w, 0xfff7fafau);
    const auto read_start = std::chrono::steady_clock::now();
    const std::vector<ParticleRecord>& particles = sim.particles();  // from the device where they live there
    last_read_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - read_start).count();
    for (const ParticleRecord& p : particles) {
      const std::uint32_t colour = p.group == Group::small ? 0xffdc6428u : (p.id % 2 ? 0xff2d32d7u : 0xff46a028u);
      disk(pixels, pitch, view.x(p.x), view.y(p.y), std::max(1.0f, p.radius * view.scale), colour, w, h);
    }
    if (target_) {
      SDL_UnlockSurface(target_);
    } else {
      SDL_UnlockTexture(texture_);
      SDL_RenderCopy(renderer_, texture_, nullptr, nullptr);
    }
    const double particles_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    SDL_SetRenderDrawColor(renderer_, 30, 30, 30, 255);
    for (const hs_wall& wall : sim.walls_now()) {
      for (int o = -1; o <= 1; ++o)  // 3 px thick
        SDL_RenderDrawLineF(renderer_, view.x(wall.ax), view.y(wall.ay) + float(o), view.x(wall.bx),
                            view.y(wall.by) + float(o));
    }
    for (const BodyRecord& body : sim.bodies()) draw_body(body, view);
    if (const auto pointer = sim.pointer()) {
      SDL_SetRenderDrawColor(renderer_, 120, 40, 160, 255);
      outline(circle_points(*pointer, kStirRadius, 0.0f, view), false);
    }
    int y = 8;
    for (const std::string& line : panel) y += text(line, 10, y) + 2;
    return particles_ms;
  }

  // The last step's spans, a row per thread, over the step's wall time.
  double last_read_ms() const { return last_read_ms_; }

  void draw_timeline(const std::vector<Span>& spans, const std::vector<std::string>& tracks, std::int64_t t0,
                     std::int64_t t1, const View& view) {
    if (spans.empty() || t1 <= t0) return;
    std::vector<int> rows;  // tracks with spans, in track order
    for (const Span& s : spans)
      if (std::find(rows.begin(), rows.end(), s.track) == rows.end()) rows.push_back(s.track);
    std::sort(rows.begin(), rows.end());
    const float row_h = 16.0f, label_w = 110.0f, width = std::min(720.0f, view.width - 20.0f) - label_w;
    const float top = view.height - 10.0f - row_h * float(rows.size()) - 16.0f;
    SDL_SetRenderDrawBlendMode(renderer_, SDL_BLENDMODE_BLEND);
    SDL_SetRenderDrawColor(renderer_, 255, 255, 255, 215);
    const SDL_FRect box{6.0f, top - 4.0f, label_w + width + 12.0f, row_h * float(rows.size()) + 24.0f};
    SDL_RenderFillRectF(renderer_, &box);
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const float y = top + row_h * float(r);
      const int track = rows[r];
      text(std::size_t(track) < tracks.size() ? tracks[std::size_t(track)] : "?", 10, int(y));
      for (const Span& s : spans) {
        if (s.track != track) continue;
        const float x0 = 10.0f + label_w + width * float(double(std::max(s.start_ns, t0) - t0) / double(t1 - t0));
        const float x1 = 10.0f + label_w + width * float(double(std::min(s.end_ns, t1) - t0) / double(t1 - t0));
        switch (s.kind) {
          case SpanKind::cpu: SDL_SetRenderDrawColor(renderer_, 70, 160, 70, 255); break;
          case SpanKind::device: SDL_SetRenderDrawColor(renderer_, 50, 100, 210, 255); break;
          case SpanKind::copy: SDL_SetRenderDrawColor(renderer_, 230, 140, 30, 255); break;
          case SpanKind::wait: SDL_SetRenderDrawColor(renderer_, 190, 190, 190, 255); break;
        }
        const SDL_FRect bar{x0, y + 2.0f, std::max(1.0f, x1 - x0), row_h - 4.0f};
        SDL_RenderFillRectF(renderer_, &bar);
      }
    }
    char caption[128];
    std::snprintf(caption, sizeof caption, "last step: %.2f ms   green cpu, blue device, orange copy, grey wait",
                  double(t1 - t0) * 1e-6);
    text(caption, 10, int(top + row_h * float(rows.size())));
  }

  ~Renderer() {
    if (texture_) SDL_DestroyTexture(texture_);
  }
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

 private:
  static std::vector<SDL_FPoint> circle_points(std::array<float, 2> centre, float radius, float angle, const View& view) {
    std::vector<SDL_FPoint> points;
    for (int k = 0; k < 32; ++k) {
      const float a = angle + float(k) * (2.0f * float(M_PI) / 32.0f);
      points.push_back({view.x(centre[0] + radius * std::cos(a)), view.y(centre[1] + radius * std::sin(a))});
    }
    return points;
  }
  // A closed outline, 2 px thick; with `spoke`, a line from the first point to the centre of all.
  void outline(std::vector<SDL_FPoint> points, bool spoke) {
    if (points.empty()) return;
    SDL_FPoint centre{0.0f, 0.0f};
    for (const SDL_FPoint& p : points) centre = {centre.x + p.x / float(points.size()), centre.y + p.y / float(points.size())};
    const SDL_FPoint first = points.front();
    points.push_back(first);
    for (float o : {0.0f, 1.0f}) {
      std::vector<SDL_FPoint> shifted = points;
      for (SDL_FPoint& p : shifted) p.y += o;
      SDL_RenderDrawLinesF(renderer_, shifted.data(), int(shifted.size()));
    }
    if (spoke) SDL_RenderDrawLineF(renderer_, centre.x, centre.y, first.x, first.y);
  }
  // A body: filled (a triangle fan) and outlined; circles get a spoke so they are seen to roll.
  void draw_body(const BodyRecord& body, const View& view) {
    std::vector<SDL_FPoint> points;
    if (body.shape == BodyShape::circle) {
      points = circle_points(body.position, body.radius, body.angle, view);
    } else {
      for (const auto& v : body.outline) points.push_back({view.x(v[0]), view.y(v[1])});
    }
    std::vector<SDL_Vertex> fan;
    const SDL_Color fill{222, 184, 120, 235};
    for (std::size_t k = 1; k + 1 < points.size(); ++k)
      for (const SDL_FPoint& p : {points[0], points[k], points[k + 1]}) fan.push_back({p, fill, {0.0f, 0.0f}});
    SDL_SetRenderDrawBlendMode(renderer_, SDL_BLENDMODE_BLEND);
    SDL_RenderGeometry(renderer_, nullptr, fan.data(), int(fan.size()), nullptr, 0);
    SDL_SetRenderDrawColor(renderer_, 110, 70, 25, 255);
    outline(points, body.shape == BodyShape::circle);
  }

  static void disk(std::uint32_t* pixels, int pitch, float cx, float cy, float r, std::uint32_t colour, int w, int h) {
    const int y0 = std::max(0, int(cy - r)), y1 = std::min(h - 1, int(cy + r));
    for (int y = y0; y <= y1; ++y) {
      const float dy = float(y) + 0.5f - cy;
      const float half = std::sqrt(std::max(0.0f, r * r - dy * dy));
      const int x0 = std::max(0, int(cx - half)), x1 = std::min(w - 1, int(cx + half));
      std::uint32_t* row = pixels + std::size_t(y) * std::size_t(pitch);
      for (int x = x0; x <= x1; ++x) row[x] = colour;
    }
  }
  int text(const std::string& s, int x, int y) {
    if (!font_ || s.empty()) return 14;
    SDL_Surface* surface = TTF_RenderUTF8_Blended(font_, s.c_str(), SDL_Color{20, 20, 20, 255});
    if (!surface) return 14;
    SDL_Texture* texture = SDL_CreateTextureFromSurface(renderer_, surface);
    const SDL_Rect box{x - 4, y - 1, surface->w + 8, surface->h + 2}, at{x, y, surface->w, surface->h};
    SDL_SetRenderDrawBlendMode(renderer_, SDL_BLENDMODE_BLEND);
    SDL_SetRenderDrawColor(renderer_, 255, 255, 255, 200);
    SDL_RenderFillRect(renderer_, &box);
    SDL_RenderCopy(renderer_, texture, nullptr, &at);
    const int h = surface->h;
    SDL_DestroyTexture(texture);
    SDL_FreeSurface(surface);
    return h;
  }

  SDL_Renderer* renderer_;
  TTF_Font* font_;
  SDL_Surface* target_;
  SDL_Texture* texture_ = nullptr;
  int texture_w_ = 0, texture_h_ = 0;
  double last_read_ms_ = 0.0;
};

TTF_Font* open_font() {
  for (const char* path : {"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/TTF/DejaVuSans.ttf"})
    if (TTF_Font* f = TTF_OpenFont(path, 14)) return f;
  std::fprintf(stderr, "wavemachine: no DejaVu font (apt-get install fonts-dejavu-core): the panel has no text\n");
  return nullptr;
}

// The panel: modes, counts, ms per phase of the last step, frame rate.
std::vector<std::string> panel_lines(Simulation& sim, double fps, double step_ms, float amplitude_deg, float period) {
  char line[256];
  std::vector<std::string> lines;
  std::snprintf(line, sizeof line, "%s", sim.description().c_str());
  lines.push_back(line);
  std::snprintf(line, sizeof line, "%zu small + %zu large particles, %zu bodies   t = %.3f s   step %.2f ms   %.1f frames/s",
                sim.scene().small.size(), sim.scene().large.size(), sim.scene().bodies.size(), sim.time(), step_ms, fps);
  lines.push_back(line);
  std::snprintf(line, sizeof line, "rocking %.1f deg, period %.1f s   [space] pause [S] step [R] reset [M] memory [E] mode "
                "[arrows] rocking [T] timeline [P] screenshot; mouse: drag a large particle or stir", amplitude_deg, period);
  lines.push_back(line);
  const StepProfile& profile = sim.last_profile();
  for (const auto& [phase, name] : EnumNames<Phase>::table) {
    if (phase == Phase::step || profile[phase] == 0.0) continue;  // the mode has no such work
    std::snprintf(line, sizeof line, "  %-48s %6.2f ms", phase_label(phase), profile[phase]);
    lines.push_back(line);
  }
  return lines;
}

struct Demo {
  Options options;
  Scene scene;
  std::unique_ptr<Simulation> sim;
  std::vector<double> step_ms;
  std::int64_t last_step_start_ns = 0, last_step_end_ns = 0;  // for the mini-timeline

  void start(const Scene& from) { sim = std::make_unique<Simulation>(from, SimulationOptions{options.mode, "", 0, options.shared}); }
  // Steps one frame; false after a blow-up (reported, the last good state stays).
  bool advance() {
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
  double recent_step_ms() const {
    if (step_ms.empty()) return 0.0;
    return percentiles(std::vector<double>(step_ms.end() - std::min<std::ptrdiff_t>(std::ptrdiff_t(step_ms.size()), 200), step_ms.end())).median;
  }
};

float rocking_amplitude_deg(const Simulation& sim) {
  const auto& walls = sim.scene().walls;
  return walls.empty() || !walls[0].motion ? 0.0f : walls[0].motion->rotation_amplitude * 57.29578f;
}
float rocking_period(const Simulation& sim) {
  const auto& walls = sim.scene().walls;
  return walls.empty() || !walls[0].motion ? 0.0f : walls[0].motion->period;
}

// Changes the rocking of wall group 0, keeping the tank's angle continuous:
// the sine's argument is kept at the current time (period), and amplitude
// changes are applied in small steps by the caller.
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

int run_headless(Demo& demo) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(demo.options.out, ec);
  if (ec) {
    std::fprintf(stderr, "wavemachine: cannot create '%s': %s\n", demo.options.out.c_str(), ec.message().c_str());
    return 1;
  }
  const Options& o = demo.options;
  SDL_Surface* surface = SDL_CreateRGBSurfaceWithFormat(0, o.width, o.height, 32, SDL_PIXELFORMAT_RGBA32);
  SDL_Renderer* sdl_renderer = surface ? SDL_CreateSoftwareRenderer(surface) : nullptr;
  if (!sdl_renderer) {
    std::fprintf(stderr, "wavemachine: cannot create a software renderer: %s\n", SDL_GetError());
    return 1;
  }
  TTF_Font* font = open_font();
  Renderer renderer(sdl_renderer, font, surface);
  const View view(demo.scene, o.width, o.height);
  std::vector<double> draw_ms, particles_ms, read_ms;
  int written = 0;
  for (int frame = 0; frame < o.frames && !g_interrupted; ++frame) {
    if (frame > 0 && !demo.advance()) break;
    const auto t0 = std::chrono::steady_clock::now();
    particles_ms.push_back(renderer.draw(
        *demo.sim, view,
        panel_lines(*demo.sim, 0.0, demo.recent_step_ms(), rocking_amplitude_deg(*demo.sim), rocking_period(*demo.sim))));
    draw_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    read_ms.push_back(renderer.last_read_ms());
    char name[64];
    std::snprintf(name, sizeof name, "/frame_%05d.png", frame);
    if (IMG_SavePNG(surface, (o.out + name).c_str()) != 0) {
      std::fprintf(stderr, "wavemachine: cannot write %s%s: %s\n", o.out.c_str(), name, IMG_GetError());
      break;
    }
    ++written;
  }
  std::printf("wavemachine: wrote %d frames to %s (%d steps a frame, t = %.3f s)\n", written, o.out.c_str(),
              o.steps_per_frame, demo.sim->time());
  if (o.bench) {
    std::printf("wavemachine: drawing %zu particles %.3f ms a frame (of which %.3f ms reading them back), the "
                "whole frame with the panel %.3f ms, a simulation step %.3f ms (medians)\n",
                demo.sim->particles().size(), percentiles(particles_ms).median, percentiles(read_ms).median,
                percentiles(draw_ms).median, percentiles(demo.step_ms).median);
  }
  if (std::system("command -v convert >/dev/null 2>&1 && convert -version 2>/dev/null | grep -q ImageMagick") == 0 &&
      written > 1) {
    const std::string gif = o.out + "/wavemachine.gif";
    const std::string cmd = "convert -delay 4 -loop 0 '" + o.out + "/frame_*.png' '" + gif + "' 2>/dev/null";
    if (std::system(cmd.c_str()) == 0) std::printf("wavemachine: wrote %s\n", gif.c_str());
  }
  if (font) TTF_CloseFont(font);
  SDL_DestroyRenderer(sdl_renderer);
  SDL_FreeSurface(surface);
  return written > 0 ? 0 : 1;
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
  bool paused = false, quit = false, single = false, timeline = false, screenshot = false;
  int screenshots = 0;
  int dragged = -1;          // the large particle the mouse holds
  bool stirring = false;
  std::vector<Span> last_spans;
  float target_amplitude = rocking_amplitude_deg(*demo.sim), period = rocking_period(*demo.sim);
  auto last = std::chrono::steady_clock::now();
  double fps = 0.0;
  while (!quit && !g_interrupted) {
    int w = 0, h = 0;
    SDL_GetRendererOutputSize(sdl_renderer, &w, &h);
    const View view(demo.scene, w, h);
    for (SDL_Event e; SDL_PollEvent(&e);) {
      if (e.type == SDL_QUIT) quit = true;
      // The window's points may not be the renderer's pixels (high DPI).
      int window_w = 0, window_h = 0;
      SDL_GetWindowSize(window, &window_w, &window_h);
      auto world = [&](int px, int py) {
        const float sx = window_w > 0 ? float(w) / float(window_w) : 1.0f, sy = window_h > 0 ? float(h) / float(window_h) : 1.0f;
        return std::array<float, 2>{view.wx(float(px) * sx), view.wy(float(py) * sy)};
      };
      if (e.type == SDL_MOUSEBUTTONDOWN && e.button.button == SDL_BUTTON_LEFT) {
        const std::array<float, 2> at = world(e.button.x, e.button.y);
        dragged = demo.sim->large_particle_at(at, 4.0f / view.scale);
        if (dragged >= 0) {
          demo.sim->drag_large(dragged, at);
        } else {
          stirring = true;
          demo.sim->set_pointer(at, kStirRadius);
        }
      } else if (e.type == SDL_MOUSEMOTION && (dragged >= 0 || stirring)) {
        const std::array<float, 2> at = world(e.motion.x, e.motion.y);
        if (dragged >= 0) demo.sim->drag_large(dragged, at);
        else demo.sim->set_pointer(at, kStirRadius);
      } else if (e.type == SDL_MOUSEBUTTONUP && e.button.button == SDL_BUTTON_LEFT) {
        demo.sim->drag_large(-1, std::nullopt);
        demo.sim->set_pointer(std::nullopt, kStirRadius);
        dragged = -1;
        stirring = false;
      }
      if (e.type != SDL_KEYDOWN) continue;
      switch (e.key.keysym.sym) {
        case SDLK_ESCAPE: quit = true; break;
        case SDLK_SPACE: paused = !paused; break;
        case SDLK_s: single = true; break;
        case SDLK_r: demo.start(demo.scene); dragged = -1; stirring = false; target_amplitude = rocking_amplitude_deg(*demo.sim); period = rocking_period(*demo.sim); break;
        case SDLK_m: demo.options.shared = !demo.options.shared; demo.start(demo.sim->scene_now()); break;
        case SDLK_e: {
          const Mode order[] = {Mode::hetero, Mode::gpu, Mode::cpu, Mode::reference};
          int k = 0;
          while (order[k] != demo.options.mode) ++k;
          demo.options.mode = order[(k + 1) % 4];
          demo.start(demo.sim->scene_now());
          break;
        }
        case SDLK_p: screenshot = true; break;
        case SDLK_t:
          // The queue times its commands only when tracing is on as it is made: restart.
          timeline = !timeline;
          Trace::instance().set_enabled(timeline);
          Trace::instance().collect();
          demo.start(demo.sim->scene_now());
          break;
        case SDLK_UP: target_amplitude = std::min(45.0f, target_amplitude + 1.0f); break;
        case SDLK_DOWN: target_amplitude = std::max(0.0f, target_amplitude - 1.0f); break;
        case SDLK_RIGHT: period = std::min(20.0f, period + 0.5f); set_rocking(*demo.sim, rocking_amplitude_deg(*demo.sim), period); break;
        case SDLK_LEFT: period = std::max(1.0f, period - 0.5f); set_rocking(*demo.sim, rocking_amplitude_deg(*demo.sim), period); break;
        default: break;
      }
    }
    // Amplitude changes in small steps, so the tank never jumps.
    const float amplitude = rocking_amplitude_deg(*demo.sim);
    if (std::abs(amplitude - target_amplitude) > 1e-3f)
      set_rocking(*demo.sim, amplitude + std::clamp(target_amplitude - amplitude, -0.02f, 0.02f), period);
    if ((!paused || single) && !demo.advance()) paused = true;
    single = false;
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - last).count();
    last = now;
    fps = 0.9 * fps + 0.1 * (dt > 0 ? 1.0 / dt : 0.0);
    renderer.draw(*demo.sim, view, panel_lines(*demo.sim, fps, demo.recent_step_ms(), amplitude, period));
    if (timeline) {
      std::vector<Span> spans = Trace::instance().collect();
      if (!spans.empty()) {  // keep the last step's (kept while paused)
        last_spans.clear();
        for (const Span& s : spans)
          if (s.end_ns > demo.last_step_start_ns && s.start_ns < demo.last_step_end_ns) last_spans.push_back(s);
      }
      renderer.draw_timeline(last_spans, Trace::instance().tracks(), demo.last_step_start_ns, demo.last_step_end_ns, view);
    }
    if (screenshot) {  // before presenting: the back buffer is this frame
      screenshot = false;
      SDL_Surface* shot = SDL_CreateRGBSurfaceWithFormat(0, w, h, 32, SDL_PIXELFORMAT_RGBA32);
      char name[64];
      std::snprintf(name, sizeof name, "wavemachine-screenshot-%d.png", ++screenshots);
      if (shot && SDL_RenderReadPixels(sdl_renderer, nullptr, SDL_PIXELFORMAT_RGBA32, shot->pixels, shot->pitch) == 0 &&
          IMG_SavePNG(shot, name) == 0)
        std::printf("wavemachine: wrote %s\n", name);
      else
        std::fprintf(stderr, "wavemachine: cannot save %s: %s\n", name, SDL_GetError());
      if (shot) SDL_FreeSurface(shot);
    }
    SDL_RenderPresent(sdl_renderer);
  }
  if (font) TTF_CloseFont(font);
  SDL_DestroyRenderer(sdl_renderer);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Demo demo;
  demo.options = parse(argc, argv);
  std::signal(SIGINT, on_sigint);
  try {
    demo.scene = load_scene(demo.options.scene);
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
