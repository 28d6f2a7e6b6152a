// An animated GIF written frame by frame through giflib, for the wave
// machine's headless runs: each frame quantized to its own 256 colours
// (GifQuantizeBuffer), the whole looping forever.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

struct GifFileType;

namespace hetsim::demo {

class GifWriter {
 public:
  // Creates `path` for frames of width x height pixels, each shown for
  // delay_cs hundredths of a second. Throws std::runtime_error naming the
  // file.
  GifWriter(std::string path, int width, int height, int delay_cs);
  ~GifWriter();  // closes the file if close() was not called (errors then go unreported)
  GifWriter(const GifWriter&) = delete;
  GifWriter& operator=(const GifWriter&) = delete;

  // One frame: width x height pixels of bytes R, G, B, A, rows `pitch` bytes
  // apart. Throws std::runtime_error naming the file.
  void add_frame(const std::uint8_t* rgba, int pitch);
  // Finishes the file. Throws std::runtime_error naming the file.
  void close();

  const std::string& path() const { return path_; }
  int frames() const { return frames_; }

 private:
  [[noreturn]] void fail(const char* what, int error);

  std::string path_;
  int width_, height_, delay_cs_;
  GifFileType* gif_ = nullptr;
  int frames_ = 0;
  std::vector<std::uint8_t> red_, green_, blue_, indices_;
};

}  // namespace hetsim::demo
