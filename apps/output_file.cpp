#include "apps/output_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include "host/errors.h"

namespace hetsim {
namespace {

std::string cannot_write(const std::string& path, const std::string& reason) {
  return "cannot write '" + cut_for_message(path, kMaxQuotedPath) + "': " + reason;
}

std::string folder_of(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  return cut_for_message(slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash), kMaxQuotedPath);
}

// The mode a new file gets from open(2): 0666 less the umask (mkstemp's
// files are 0600). Reading the umask sets it for a moment: outputs are
// opened before any worker thread creates files.
mode_t new_file_mode() {
  const mode_t mask = umask(0);
  umask(mask);
  return 0666 & ~mask;
}

}  // namespace

OutputFile::OutputFile(std::string path) : path_(std::move(path)) {
  if (path_.empty()) throw Error(cannot_write(path_, "the name is empty"));
  struct stat link{}, target{};
  const bool named = lstat(path_.c_str(), &link) == 0;
  const bool exists = stat(path_.c_str(), &target) == 0;
  if (exists && S_ISDIR(target.st_mode)) throw Error(cannot_write(path_, "it is a directory"));
  int fd = -1;
  if (named && !S_ISREG(link.st_mode)) {
    // A device, a FIFO or a symbolic link (/dev/stdout is one, into
    // /proc/self/fd): in place, through the link, as a rename would replace
    // the node or the link itself. O_NONBLOCK so a FIFO without a reader
    // fails at once (ENXIO) instead of blocking; then blocking writes. A
    // regular file behind a link is emptied at the first write, not now.
    fd = open(path_.c_str(), O_WRONLY | O_CREAT | O_NONBLOCK | O_CLOEXEC, 0666);
    if (fd < 0) {
      const int error = errno;
      throw Error(cannot_write(path_, error == ENXIO ? "a FIFO that no process reads" : std::strerror(error)));
    }
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) & ~O_NONBLOCK);
    struct stat opened{};
    truncate_at_first_write_ = fstat(fd, &opened) == 0 && S_ISREG(opened.st_mode);
  } else {
    std::string temp = path_ + ".tmpXXXXXX";
    fd = mkstemp(temp.data());
    if (fd < 0) {
      const int error = errno;
      throw Error(cannot_write(path_, std::string(std::strerror(error)) + " (check that the folder '" + folder_of(path_) +
                                          "' exists and is writable)"));
    }
    fchmod(fd, new_file_mode());
    temp_path_ = std::move(temp);
  }
  file_ = fdopen(fd, "wb");
  if (!file_) {
    const int error = errno;
    close(fd);
    if (!temp_path_.empty()) unlink(temp_path_.c_str());
    throw Error(cannot_write(path_, std::strerror(error)));
  }
}

OutputFile::OutputFile(OutputFile&& other) noexcept
    : path_(std::move(other.path_)),
      temp_path_(std::move(other.temp_path_)),
      file_(std::exchange(other.file_, nullptr)),
      truncate_at_first_write_(other.truncate_at_first_write_) {
  other.temp_path_.clear();
}

OutputFile::~OutputFile() {
  if (file_) std::fclose(file_);
  if (!temp_path_.empty()) unlink(temp_path_.c_str());
}

void OutputFile::write(std::string_view text) {
  if (!file_) throw Error("writing '" + cut_for_message(path_, kMaxQuotedPath) + "' after it was committed");
  if (std::exchange(truncate_at_first_write_, false) && ftruncate(fileno(file_), 0) != 0) fail(errno);
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size()) fail(errno);
}

void OutputFile::fail(int error) {
  if (file_) std::fclose(std::exchange(file_, nullptr));
  if (!temp_path_.empty()) unlink(temp_path_.c_str());
  temp_path_.clear();
  throw Error("writing '" + cut_for_message(path_, kMaxQuotedPath) + "' failed: " + std::strerror(error != 0 ? error : EIO));
}

void OutputFile::commit() {
  if (!file_) throw Error("writing '" + cut_for_message(path_, kMaxQuotedPath) + "' after it was committed");
  if (std::ferror(file_) || std::fflush(file_) != 0) fail(errno);
  if (std::fclose(std::exchange(file_, nullptr)) != 0) fail(errno);
  if (temp_path_.empty()) return;
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) fail(errno);
  temp_path_.clear();
}

}  // namespace hetsim
