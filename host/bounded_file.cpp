#include "host/bounded_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>

namespace hetsim {
namespace {

std::string size_text(std::size_t bytes) {
  return bytes % (1 << 20) == 0 ? std::to_string(bytes >> 20) + " MiB" : std::to_string(bytes) + " bytes";
}

// Closes the descriptor on every way out.
struct Descriptor {
  int fd;
  ~Descriptor() {
    if (fd >= 0) close(fd);
  }
};

}  // namespace

std::string read_bounded_file(const std::string& path, std::size_t max_bytes, const std::string& what) {
  // O_NONBLOCK: opening a FIFO that no one writes returns at once (and is
  // then refused as not a regular file); a regular file ignores it.
  const Descriptor file{open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC)};
  if (file.fd < 0) throw FileReadError("cannot open " + what + ": " + std::strerror(errno));
  struct stat info{};
  if (fstat(file.fd, &info) != 0) throw FileReadError("cannot read " + what + ": " + std::strerror(errno));
  if (S_ISDIR(info.st_mode)) throw FileReadError(what + " is a directory; give a JSON file");
  if (!S_ISREG(info.st_mode))
    throw FileReadError(what + " is not a regular file (a FIFO, a device or a socket); give a JSON file");
  if (std::uintmax_t(info.st_size) > max_bytes)
    throw FileReadError(what + " holds " + std::to_string(info.st_size) + " bytes, more than the " +
                        size_text(max_bytes) + " allowed");
  std::string text;
  text.reserve(std::size_t(info.st_size));
  char buffer[1 << 16];
  // Up to one byte past the bound, in case the file grows while read.
  while (text.size() <= max_bytes) {
    const ssize_t n = read(file.fd, buffer, sizeof buffer);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      throw FileReadError("cannot read " + what + ": " + std::strerror(errno));
    }
    text.append(buffer, std::size_t(n));
  }
  if (text.size() > max_bytes)
    throw FileReadError(what + " grew past the " + size_text(max_bytes) + " allowed while it was read");
  return text;
}

}  // namespace hetsim
