// Error types. Every error a user can cause says what to do about it; scene
// errors name the file, the field (a JSON path such as small.fills[0].count)
// and the offending value.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

namespace hetsim {

// Text a user gave (a value, a key, a field path, an option's argument, a
// file's path), cut for a one-line message: at most `max` bytes, "..."
// where cut, never inside a UTF-8 sequence, and control characters written
// as escapes (\n, \x01), so one huge or multi-line key, value or path
// cannot flood the line or break it in two.
inline constexpr std::size_t kMaxQuotedText = 60;
// Paths get more room: a real one is rarely longer.
inline constexpr std::size_t kMaxQuotedPath = 200;
inline std::string cut_for_message(std::string_view text, std::size_t max = kMaxQuotedText) {
  std::string out;
  for (const char c : text) {
    if (out.size() > max) break;  // enough to know it is cut: a huge text costs no more
    const auto byte = static_cast<unsigned char>(c);
    if (byte >= 0x20 && byte != 0x7f) {
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c == '\r') {
      out += "\\r";
    } else {
      constexpr char kHex[] = "0123456789abcdef";
      out += {'\\', 'x', kHex[byte >> 4], kHex[byte & 15]};
    }
  }
  if (out.size() <= max) return out;
  std::size_t n = max - 3;
  while (n > 0 && (static_cast<unsigned char>(out[n]) & 0xC0) == 0x80) --n;
  out.resize(n);
  return out + "...";
}

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class SceneError : public Error {
 public:
  SceneError(std::string file, std::string field, std::string value, const std::string& reason)
      : Error(cut_for_message(file, kMaxQuotedPath) + (field.empty() ? "" : ": field '" + cut_for_message(field) + "'") +
              (value.empty() ? "" : " = " + cut_for_message(value)) + ": " + reason),
        file_(std::move(file)),
        field_(std::move(field)),
        value_(std::move(value)) {}
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  const std::string& value() const { return value_; }

 private:
  std::string file_, field_, value_;
};

// No usable OpenCL platform or device, or a kernel that does not build.
class DeviceError : public Error {
 public:
  using Error::Error;
};

}  // namespace hetsim
