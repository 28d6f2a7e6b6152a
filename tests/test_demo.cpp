// The wave machine demo, headless: it renders frames that are not blank, and
// in which the particles moved, and an animated GIF of them; and over one
// rocking period of the default fluid scene the liquid sloshes with the tank.
#include <SDL.h>
#include <SDL_image.h>
#include <gif_lib.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sys/wait.h>
#include <fstream>
#include <sstream>
#include <cstring>
#include <vector>
#include <filesystem>
#include <string>

namespace {

struct Pixels {
  int w = 0, h = 0;
  std::vector<std::uint32_t> rgba;
};

Pixels load(const std::string& path) {
  Pixels p;
  SDL_Surface* loaded = IMG_Load(path.c_str());
  if (!loaded) return p;
  SDL_Surface* surface = SDL_ConvertSurfaceFormat(loaded, SDL_PIXELFORMAT_RGBA32, 0);
  SDL_FreeSurface(loaded);
  p.w = surface->w;
  p.h = surface->h;
  p.rgba.resize(std::size_t(p.w) * std::size_t(p.h));
  for (int y = 0; y < p.h; ++y)
    std::memcpy(p.rgba.data() + std::size_t(y) * std::size_t(p.w),
                static_cast<const char*>(surface->pixels) + y * surface->pitch, std::size_t(p.w) * 4);
  SDL_FreeSurface(surface);
  return p;
}

bool bluish(std::uint32_t c) {  // RGBA32 in memory: R, G, B, A
  const int r = int(c & 0xff), g = int((c >> 8) & 0xff), b = int((c >> 16) & 0xff);
  return b > 150 && r < 100 && g < 150;
}

TEST(WavemachineDemo, HeadlessFramesAreNotBlankAndParticlesMove) {
  const std::string dir = ::testing::TempDir() + "hetsim_demo_frames";
  std::filesystem::remove_all(dir);
  const std::string command = std::string(HETSIM_WAVEMACHINE) + " --headless --frames 3 --steps-per-frame 1500 --size 480x270 --scene " +
                              HETSIM_SOURCE_DIR + "/scenes/settling_column.json --out " + dir + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const Pixels first = load(dir + "/frame_00000.png"), last = load(dir + "/frame_00002.png");
  ASSERT_EQ(first.w, 480);
  ASSERT_EQ(last.h, 270);
  // Below the panel: the column of blue particles.
  std::size_t blue = 0, changed = 0;
  for (int y = first.h / 3; y < first.h; ++y)
    for (int x = 0; x < first.w; ++x) {
      const std::size_t i = std::size_t(y) * std::size_t(first.w) + std::size_t(x);
      blue += bluish(last.rgba[i]) ? 1 : 0;
      changed += first.rgba[i] != last.rgba[i] ? 1 : 0;
    }
  EXPECT_GT(blue, 500u) << "the frame shows no particles";
  EXPECT_GT(changed, 200u) << "the particles did not move between frames";

  // The GIF beside them, read back: one image per frame, each the frames' size.
  const std::string gif_path = dir + "/wavemachine.gif";
  int error = 0;
  GifFileType* gif = DGifOpenFileName(gif_path.c_str(), &error);
  ASSERT_NE(gif, nullptr) << gif_path << ": " << GifErrorString(error);
  EXPECT_EQ(DGifSlurp(gif), GIF_OK) << gif_path << ": " << GifErrorString(gif->Error);
  EXPECT_EQ(gif->SWidth, 480);
  EXPECT_EQ(gif->SHeight, 270);
  ASSERT_EQ(gif->ImageCount, 3);
  for (int i = 0; i < gif->ImageCount; ++i) {
    const SavedImage& image = gif->SavedImages[i];
    ASSERT_EQ(image.ImageDesc.Width, 480) << "image " << i;
    ASSERT_EQ(image.ImageDesc.Height, 270) << "image " << i;
    EXPECT_NE(image.ImageDesc.ColorMap ? image.ImageDesc.ColorMap : gif->SColorMap, nullptr) << "image " << i;
    GraphicsControlBlock timing{};
    EXPECT_EQ(DGifSavedExtensionToGCB(gif, i, &timing), GIF_OK) << "image " << i << " has no delay";
    EXPECT_GT(timing.DelayTime, 0) << "image " << i;
  }
  // The last GIF image's colours are the last PNG's, to the quantizer's error.
  const SavedImage& image = gif->SavedImages[2];
  const ColorMapObject* map = image.ImageDesc.ColorMap ? image.ImageDesc.ColorMap : gif->SColorMap;
  std::size_t close = 0;
  for (std::size_t i = 0; i < last.rgba.size(); ++i) {
    const GifColorType c = map->Colors[image.RasterBits[i]];
    const std::uint32_t p = last.rgba[i];
    const int dr = std::abs(int(c.Red) - int(p & 0xff)), dg = std::abs(int(c.Green) - int((p >> 8) & 0xff)),
              db = std::abs(int(c.Blue) - int((p >> 16) & 0xff));
    close += dr + dg + db <= 48 ? 1 : 0;
  }
  EXPECT_GT(close, last.rgba.size() * 95 / 100) << "the GIF's last image is not the last frame";
  DGifCloseFile(gif, &error);
}

TEST(WavemachineDemo, NoDisplayFallsBackToHeadlessAndSaysSo) {
  const std::string dir = ::testing::TempDir() + "hetsim_demo_nodisplay";
  std::filesystem::remove_all(dir);
  const std::string log = dir + ".log";
  const std::string command = "env -u DISPLAY -u WAYLAND_DISPLAY " + std::string(HETSIM_WAVEMACHINE) +
                              " --frames 1 --size 160x90 --scene " + HETSIM_SOURCE_DIR + "/scenes/head_on.json --out " + dir +
                              " > " + log + " 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/frame_00000.png"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/wavemachine.gif"));
  std::FILE* f = std::fopen(log.c_str(), "r");
  ASSERT_TRUE(f);
  char buffer[4096] = {};
  const std::size_t n = std::fread(buffer, 1, sizeof buffer - 1, f);
  std::fclose(f);
  EXPECT_NE(std::string(buffer, n).find("no display"), std::string::npos) << buffer;
}

// The liquid's cross-section at rest in the tank tilted by `angle` (rad):
// the tank [-3, 3] x [-1.5, 1.5] (scenes/wavemachine_live.json), rotated
// about the origin, cut by the level surface that leaves `area` below it.
// Returns the centroid in the tank's frame: the quasi-static (level
// surface) response a slow rocking would give.
std::array<double, 2> level_liquid_centroid(double angle, double area) {
  using P = std::array<double, 2>;
  const double c = std::cos(angle), s = std::sin(angle);
  const P tank[4] = {{-3, -1.5}, {3, -1.5}, {3, 1.5}, {-3, 1.5}};
  auto below = [&](double level, double* out_area) {  // world y < level, clipped (Sutherland-Hodgman), in the tank frame
    std::vector<P> poly;
    for (int k = 0; k < 4; ++k) {
      const P a = tank[k], b = tank[(k + 1) % 4];
      const double ya = a[0] * s + a[1] * c - level, yb = b[0] * s + b[1] * c - level;  // world y - level
      if (ya < 0) poly.push_back(a);
      if ((ya < 0) != (yb < 0)) {
        const double t = ya / (ya - yb);
        poly.push_back({a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])});
      }
    }
    double twice = 0, cx = 0, cy = 0;
    for (std::size_t k = 0; k < poly.size(); ++k) {
      const P a = poly[k], b = poly[(k + 1) % poly.size()];
      const double cross = a[0] * b[1] - b[0] * a[1];
      twice += cross;
      cx += (a[0] + b[0]) * cross;
      cy += (a[1] + b[1]) * cross;
    }
    *out_area = 0.5 * twice;
    return twice != 0 ? P{cx / (3 * twice), cy / (3 * twice)} : P{0, 0};
  };
  double lo = -3.5, hi = 3.5, a = 0;
  P centroid{0, 0};
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    centroid = below(mid, &a);
    (a < area ? lo : hi) = mid;
  }
  return centroid;
}

TEST(WavemachineDemo, TheSmallestCountRunsAndOneBelowIsRefused) {
  // --count's minimum keeps the liquid's particles smaller than the large
  // ones (at 500 a large one was squeezed out within 0.16 s).
  const std::string dir = ::testing::TempDir() + "hetsim_demo_min_count";
  std::filesystem::remove_all(dir);
  const std::string base = std::string(HETSIM_WAVEMACHINE) + " --headless --mode cpu --seconds 0.5 --size 160x90 --out " + dir;
  EXPECT_EQ(std::system((base + " --count 1000 > /dev/null 2>&1").c_str()), 0) << base << " --count 1000";
  EXPECT_TRUE(std::filesystem::exists(dir + "/frame_00012.png"));
  const int refused = std::system((base + " --count 999 > /dev/null 2>&1").c_str());
  EXPECT_TRUE(WIFEXITED(refused) && WEXITSTATUS(refused) == 2) << "a count below the minimum is a usage error";
}

TEST(WavemachineDemo, TheLiquidSloshesWithTheTankOverOnePeriod) {
  // The default scene (the fluid wave machine: liquid, 64 large particles,
  // five bodies; +-15 deg every 4 s) at 2,000 liquid particles, headless over
  // one rocking period, frames and a stats line per frame written.
  const std::string dir = ::testing::TempDir() + "hetsim_demo_waves", stats = dir + "/stats.csv";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string command = std::string(HETSIM_WAVEMACHINE) + " --headless --mode cpu --count 2000 --seconds 4 " +
                              "--size 320x180 --out " + dir + " --stats " + stats + " > " + dir + ".log 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << command << " (see " << dir << ".log)";
  // 0.04 s apart over 4 s, and the initial state.
  EXPECT_TRUE(std::filesystem::exists(dir + "/frame_00100.png"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/wavemachine.gif"));

  // The centre of mass in the tank's frame, x_t(t), fitted over the period
  // by c + a sin(wt) + b cos(wt) (least squares).
  std::ifstream in(stats);
  std::string line;
  std::getline(in, line);  // header
  const double omega = 2.0 * M_PI / 4.0;
  double m[3][3] = {}, v[3] = {};
  int rows = 0;
  double last_time = 0.0;
  while (std::getline(in, line)) {
    double frame, t, angle_deg, x, y;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf", &frame, &t, &angle_deg, &x, &y), 5) << line;
    EXPECT_NEAR(angle_deg, 15.0 * std::sin(omega * t), 1e-2) << "the tank's angle at t = " << t;
    last_time = t;
    if (t > 4.0) continue;  // the fit covers one period
    const double a = angle_deg * M_PI / 180.0, xt = x * std::cos(a) + y * std::sin(a);
    const double f[3] = {1.0, std::sin(omega * t), std::cos(omega * t)};
    for (int i = 0; i < 3; ++i) {
      v[i] += f[i] * xt;
      for (int j = 0; j < 3; ++j) m[i][j] += f[i] * f[j];
    }
    ++rows;
  }
  EXPECT_GE(last_time, 4.0) << "the film covers less than one period";
  ASSERT_GE(rows, 100);
  for (int i = 0; i < 3; ++i)  // Gaussian elimination, 3x3
    for (int j = i + 1; j < 3; ++j) {
      const double r = m[j][i] / m[i][i];
      for (int k = 0; k < 3; ++k) m[j][k] -= r * m[i][k];
      v[j] -= r * v[i];
    }
  double coef[3];
  for (int i = 2; i >= 0; --i) {
    coef[i] = v[i];
    for (int k = i + 1; k < 3; ++k) coef[i] -= m[i][k] * coef[k];
    coef[i] /= m[i][i];
  }
  // The quasi-static response to +15 deg (the right end up) puts the liquid
  // at the left: x_t = -X sin(wt), X from the level surface (a wedge of
  // 2,000 x spacing^2 = 2.45 m^2). Written as -R sin(wt - lag): a frozen bed
  // has R = 0; a liquid forced at 4 s, above its first sloshing mode (about
  // 5.5 s at this depth), lags, and starting from rest it has had one
  // period to build up.
  // The fill's spacing at 2,000 particles, as --count rescales it.
  std::ifstream scene_file(std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine_live.json");
  const nlohmann::json scene = nlohmann::json::parse(scene_file);
  const nlohmann::json& fill = scene["small"]["fills"][0];
  const double spacing = fill["spacing"].get<double>() * std::sqrt(fill["count"].get<double>() / 2000.0);
  const double quasi_static = -level_liquid_centroid(15.0 * M_PI / 180.0, 2000.0 * spacing * spacing)[0];
  const double amplitude = std::hypot(coef[1], coef[2]);
  const double lag_deg = std::atan2(coef[2], -coef[1]) * 180.0 / M_PI;
  std::printf("the liquid's centre in the tank's frame: amplitude %.3f m (quasi-static %.3f m), lag %.1f deg\n",
              amplitude, quasi_static, lag_deg);
  EXPECT_GT(quasi_static, 1.0);  // the wedge's centroid: about 1.57 m from the middle
  // At least a quarter of the quasi-static swing. The liquid goes to the low
  // end after the tilt: a lag of a quarter period (the response of a mode
  // forced at its resonance) within 60 degrees either way; a liquid that
  // led the tank, or ran against it, would fail.
  EXPECT_GT(amplitude, 0.25 * quasi_static) << "the liquid does not slosh";
  EXPECT_GT(lag_deg, 30.0);
  EXPECT_LT(lag_deg, 150.0);
}

}  // namespace
