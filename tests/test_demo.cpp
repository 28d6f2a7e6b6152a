// The wave machine demo, headless: it renders frames that are not blank, and
// in which the particles moved, and an animated GIF of them.
#include <SDL.h>
#include <SDL_image.h>
#include <gif_lib.h>
#include <gtest/gtest.h>

#include <cstdlib>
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

}  // namespace
