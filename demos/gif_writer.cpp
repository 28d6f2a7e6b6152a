// The animated GIF (see gif_writer.h).
#include "demos/gif_writer.h"

#include <fcntl.h>
#include <gif_lib.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace hetsim::demo {

namespace {

constexpr int kColours = 256;

}  // namespace

GifWriter::GifWriter(std::string path, int width, int height, int delay_cs)
    : path_(std::move(path)), width_(width), height_(height), delay_cs_(delay_cs) {
  const std::size_t pixels = std::size_t(width) * std::size_t(height);
  red_.resize(pixels);
  green_.resize(pixels);
  blue_.resize(pixels);
  indices_.resize(pixels);
  // Made as the PNGs beside it are (EGifOpenFileName would make it 0600).
  const int fd = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
  if (fd < 0) throw std::runtime_error("cannot create " + path_ + ": " + std::strerror(errno));
  int error = 0;
  gif_ = EGifOpenFileHandle(fd, &error);
  if (!gif_) {
    ::close(fd);
    fail("cannot create", error);
  }
  EGifSetGifVersion(gif_, true);  // GIF89a: delays and looping
  // No global colour map: every frame brings its own.
  if (EGifPutScreenDesc(gif_, width, height, 8, 0, nullptr) == GIF_ERROR) fail("cannot write", gif_->Error);
  // The Netscape extension: loop forever.
  const GifByteType loop[3] = {1, 0, 0};
  if (EGifPutExtensionLeader(gif_, APPLICATION_EXT_FUNC_CODE) == GIF_ERROR ||
      EGifPutExtensionBlock(gif_, 11, "NETSCAPE2.0") == GIF_ERROR || EGifPutExtensionBlock(gif_, 3, loop) == GIF_ERROR ||
      EGifPutExtensionTrailer(gif_) == GIF_ERROR)
    fail("cannot write", gif_->Error);
}

GifWriter::~GifWriter() {
  int ignored = 0;
  if (gif_) EGifCloseFile(gif_, &ignored);
}

void GifWriter::add_frame(const std::uint8_t* rgba, int pitch) {
  for (int y = 0; y < height_; ++y) {
    const std::uint8_t* row = rgba + std::ptrdiff_t(y) * pitch;
    const std::size_t at = std::size_t(y) * std::size_t(width_);
    for (int x = 0; x < width_; ++x) {
      red_[at + std::size_t(x)] = row[4 * x];
      green_[at + std::size_t(x)] = row[4 * x + 1];
      blue_[at + std::size_t(x)] = row[4 * x + 2];
    }
  }
  GifColorType colours[kColours] = {};
  int colour_count = kColours;
  if (GifQuantizeBuffer(unsigned(width_), unsigned(height_), &colour_count, red_.data(), green_.data(), blue_.data(),
                        indices_.data(), colours) == GIF_ERROR)
    fail("cannot quantize a frame for", E_GIF_ERR_NOT_ENOUGH_MEM);
  ColorMapObject* map = GifMakeMapObject(kColours, colours);
  if (!map) fail("cannot write", E_GIF_ERR_NOT_ENOUGH_MEM);
  GraphicsControlBlock timing{DISPOSAL_UNSPECIFIED, false, delay_cs_, NO_TRANSPARENT_COLOR};
  GifByteType extension[4];
  EGifGCBToExtension(&timing, extension);
  const bool written = EGifPutExtension(gif_, GRAPHICS_EXT_FUNC_CODE, 4, extension) != GIF_ERROR &&
                       EGifPutImageDesc(gif_, 0, 0, width_, height_, false, map) != GIF_ERROR;
  GifFreeMapObject(map);  // EGifPutImageDesc keeps its own copy
  if (!written) fail("cannot write", gif_->Error);
  for (int y = 0; y < height_; ++y)
    if (EGifPutLine(gif_, indices_.data() + std::size_t(y) * std::size_t(width_), width_) == GIF_ERROR)
      fail("cannot write", gif_->Error);
  ++frames_;
}

void GifWriter::close() {
  int error = 0;
  GifFileType* gif = gif_;
  gif_ = nullptr;
  if (gif && EGifCloseFile(gif, &error) == GIF_ERROR) fail("cannot write", error);
}

void GifWriter::fail(const char* what, int error) {
  int ignored = 0;
  if (gif_) EGifCloseFile(gif_, &ignored);  // a half-written file takes no more frames
  gif_ = nullptr;
  const char* why = GifErrorString(error);
  throw std::runtime_error(std::string(what) + " " + path_ + ": " + (why ? why : "giflib error " + std::to_string(error)));
}

}  // namespace hetsim::demo
