// The wave machine's drawing (see wavemachine_renderer.h).
#include "demos/wavemachine_renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace hetsim::demo {

namespace {

std::vector<SDL_FPoint> circle_points(std::array<float, 2> centre, float radius, float angle, const View& view) {
  std::vector<SDL_FPoint> points;
  for (int k = 0; k < 32; ++k) {
    const float a = angle + float(k) * (2.0f * float(M_PI) / 32.0f);
    points.push_back({view.x(centre[0] + radius * std::cos(a)), view.y(centre[1] + radius * std::sin(a))});
  }
  return points;
}

void disk(std::uint32_t* pixels, int pitch, float cx, float cy, float r, std::uint32_t colour, int w, int h) {
  const int y0 = std::max(0, int(cy - r)), y1 = std::min(h - 1, int(cy + r));
  for (int y = y0; y <= y1; ++y) {
    const float dy = float(y) + 0.5f - cy;
    const float half = std::sqrt(std::max(0.0f, r * r - dy * dy));
    const int x0 = std::max(0, int(cx - half)), x1 = std::min(w - 1, int(cx + half));
    std::uint32_t* row = pixels + std::size_t(y) * std::size_t(pitch);
    for (int x = x0; x <= x1; ++x) row[x] = colour;
  }
}

// The last step's phases, a line each: the one place the demo reads the
// step's profile.
void add_phase_lines(const StepProfile& profile, std::vector<std::string>& lines) {
  char line[256];
  for (const auto& [phase, name] : EnumNames<Phase>::table) {
    if (phase == Phase::step || profile[phase] == 0.0) continue;  // the mode has no such work
    std::snprintf(line, sizeof line, "  %-48s %6.2f ms", phase_label(phase), profile[phase]);
    lines.push_back(line);
  }
}

}  // namespace

Renderer::~Renderer() {
  if (texture_) SDL_DestroyTexture(texture_);
}

double Renderer::draw(Simulation& sim, const View& view, const std::vector<std::string>& panel) {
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
  const bool as_water = water_ && sim.scene().fluid.has_value();
  last_water_ms_ = 0.0;
  if (as_water) {
    const auto water_start = std::chrono::steady_clock::now();
    water_layer_.draw(particles, view, PixelBuffer{pixels, pitch, w, h});
    last_water_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - water_start).count();
  }
  for (const ParticleRecord& p : particles) {
    if (as_water && p.group == Group::small) continue;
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

void Renderer::draw_timeline(const std::vector<Span>& spans, const std::vector<std::string>& tracks,
                             std::int64_t t0, std::int64_t t1, const View& view) {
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

// A closed outline, 2 px thick; with `spoke`, a line from the first point to the centre of all.
void Renderer::outline(std::vector<SDL_FPoint> points, bool spoke) {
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
void Renderer::draw_body(const BodyRecord& body, const View& view) {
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

int Renderer::text(const std::string& s, int x, int y) {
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

TTF_Font* open_font() {
  for (const char* path : kDejaVuSansPaths)
    if (TTF_Font* f = TTF_OpenFont(path, 14)) return f;
  std::fprintf(stderr, "wavemachine: no DejaVu font (apt-get install fonts-dejavu-core): the panel has no text\n");
  return nullptr;
}

// The panel: modes, counts, ms per phase of the last step, frame rate.
std::vector<std::string> panel_lines(Simulation& sim, PanelDetail detail, double fps, double step_ms,
                                     double realtime_ratio, float amplitude_deg, float period) {
  char line[256];
  std::vector<std::string> lines;
  std::snprintf(line, sizeof line, "%s", sim.description().c_str());
  lines.push_back(line);
  const char* small = sim.scene().fluid ? "liquid" : "small";
  if (detail == PanelDetail::film) {
    std::snprintf(line, sizeof line, "%zu %s + %zu large, %zu bodies   t = %.2f s   rocking %.1f deg every %.1f s",
                  sim.scene().small.size(), small, sim.scene().large.size(), sim.scene().bodies.size(), sim.time(),
                  amplitude_deg, period);
    lines.push_back(line);
    return lines;
  }
  std::snprintf(line, sizeof line,
                "%zu %s + %zu large particles, %zu bodies   t = %.3f s   step %.2f ms   %.1f frames/s   %.3f x real time",
                sim.scene().small.size(), small, sim.scene().large.size(), sim.scene().bodies.size(), sim.time(),
                step_ms, fps, realtime_ratio);
  lines.push_back(line);
  std::snprintf(line, sizeof line, "rocking %.1f deg, period %.1f s   [space] pause [S] step [R] reset [M] memory [E] mode "
                "[arrows] rocking [W] water [T] timeline [P] screenshot; mouse: drag a large particle or stir", amplitude_deg, period);
  lines.push_back(line);
  add_phase_lines(sim.last_profile(), lines);
  return lines;
}

}  // namespace hetsim::demo
