// Reading a whole input file within a bound: only a regular file (a FIFO,
// a device such as /dev/zero or a directory is refused at once, without
// blocking or reading), and at most max_bytes of it.
#pragma once

#include <cstddef>
#include <string>

#include "host/errors.h"

namespace hetsim {

// The most a scene file may hold (docs/scenes.md): 64 MiB, about a million
// particles given one by one; fills describe far more in a few lines.
inline constexpr std::size_t kMaxSceneFileBytes = std::size_t(64) << 20;

// Why a file could not be read, without the file's name (the caller's error
// names it): "cannot open the scene file: No such file or directory".
class FileReadError : public Error {
 public:
  using Error::Error;
};

// `what` names the file in the reasons ("the scene file").
std::string read_bounded_file(const std::string& path, std::size_t max_bytes, const std::string& what);

}  // namespace hetsim
