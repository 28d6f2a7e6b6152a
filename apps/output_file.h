// An output file written whole or not at all. The text goes to a temporary
// file beside the target (PATH.tmpXXXXXX); commit() checks its writes, its
// flush and its close, then renames it over the target. Dropped without a
// commit (a bad scene, a device error, a failed write), the temporary file
// is removed and the target is left as it was.
//
// Opening checks the path at once, so a command can refuse an output it
// could not write before it starts working. A target that is not a regular
// file (/dev/null, /dev/full, a FIFO with a reader) or is a symbolic link
// (/dev/stdout, a link to a file) is written in place, through the link: a
// rename would replace the device or the link itself. Such a file is not
// written whole-or-nothing.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace hetsim {

class OutputFile {
 public:
  // Throws Error("cannot write 'PATH': REASON") when the path cannot be
  // written: a missing or read-only folder, a directory, a FIFO no one reads.
  explicit OutputFile(std::string path);
  ~OutputFile();
  OutputFile(OutputFile&& other) noexcept;
  OutputFile& operator=(OutputFile&&) = delete;
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  const std::string& path() const { return path_; }
  void write(std::string_view text);
  std::FILE* stream() { return file_; }  // for writers that take a FILE*
  // Throws Error("writing 'PATH' failed: REASON") on a failed write, flush,
  // close or rename (a full disk: "No space left on device").
  void commit();

 private:
  void fail(int error);  // closes, removes the temporary file, throws

  std::string path_;
  std::string temp_path_;  // empty: written in place
  std::FILE* file_ = nullptr;
  bool truncate_at_first_write_ = false;  // a regular file written in place
};

}  // namespace hetsim
