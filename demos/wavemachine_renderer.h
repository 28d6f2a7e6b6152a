// The wave machine's drawing: the particles splatted into the frame's
// pixels, then the walls, the bodies, the stirring disk, the panel and the
// mini-timeline with SDL on top.
#pragma once

#include <SDL.h>
#include <SDL_ttf.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "demos/view.h"
#include "demos/water_renderer.h"
#include "hetsim/simulation.h"
#include "host/trace.h"

namespace hetsim::demo {

// The mouse's stirring disk, in metres.
constexpr float kStirRadius = 0.06f;

// Draws the particles into a pixel buffer (a splat per disk: 50,000 small
// particles a frame cost far less than a step), a liquid's small particles
// as water (water_renderer.h) with the large ones over it, then the walls,
// the bodies and the panel with SDL on top.
class Renderer {
 public:
  // target: headless, the surface the software renderer draws on; the
  // particles then go straight into its pixels. Otherwise into a streaming
  // texture.
  Renderer(SDL_Renderer* renderer, TTF_Font* font, SDL_Surface* target = nullptr)
      : renderer_(renderer), font_(font), target_(target) {}
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Returns the ms spent on the particles (splat, water, upload, copy).
  double draw(Simulation& sim, const View& view, const std::vector<std::string>& panel);
  // The ms of draw()'s reading the particles back.
  double last_read_ms() const { return last_read_ms_; }
  // The ms of draw()'s water layer (0 when the small particles were disks).
  double last_water_ms() const { return last_water_ms_; }

  // Whether a fluid scene's small particles are drawn as water (the
  // default) or as disks. Grains are always disks.
  void set_water(bool on) { water_ = on; }
  bool water() const { return water_; }

  // The last step's spans, a row per thread, over the step's wall time.
  void draw_timeline(const std::vector<Span>& spans, const std::vector<std::string>& tracks, std::int64_t t0,
                     std::int64_t t1, const View& view);

 private:
  void outline(std::vector<SDL_FPoint> points, bool spoke);
  void draw_body(const BodyRecord& body, const View& view);
  int text(const std::string& s, int x, int y);

  SDL_Renderer* renderer_;
  TTF_Font* font_;
  SDL_Surface* target_;
  SDL_Texture* texture_ = nullptr;
  int texture_w_ = 0, texture_h_ = 0;
  double last_read_ms_ = 0.0, last_water_ms_ = 0.0;
  bool water_ = true;
  WaterLayer water_layer_;
};

// Where DejaVu Sans may be (Debian's fonts-dejavu-core first), for the text
// panel and the ImGui one.
inline constexpr std::array<const char*, 2> kDejaVuSansPaths{"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                                                             "/usr/share/fonts/TTF/DejaVuSans.ttf"};
// DejaVu Sans at 14 px, or null (said on stderr): the panel then has no text.
TTF_Font* open_font();

// The text panel. full: the modes, counts, ms per phase of the last step,
// frame rate, the simulated seconds per wall second and the keys (headless
// frames with --bench, and a window without ImGui); film: the mode, the
// counts, the time and the rocking (headless frames).
enum class PanelDetail { film, full };
std::vector<std::string> panel_lines(Simulation& sim, PanelDetail detail, double fps, double step_ms,
                                     double realtime_ratio, float amplitude_deg, float period);

}  // namespace hetsim::demo
