// Error types. Every error a user can cause says what to do about it; scene
// errors name the file, the field (a JSON path such as small.fills[0].count)
// and the offending value.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

namespace hetsim {

// Text a user gave (a value, a key, a field path, an option's argument), cut
// for a one-line message: at most kMaxQuotedText bytes, "..." where cut,
// never inside a UTF-8 sequence. One huge key or value cannot flood the line.
inline constexpr std::size_t kMaxQuotedText = 60;
inline std::string cut_for_message(std::string_view text) {
  if (text.size() <= kMaxQuotedText) return std::string(text);
  std::size_t n = kMaxQuotedText - 3;
  while (n > 0 && (static_cast<unsigned char>(text[n]) & 0xC0) == 0x80) --n;
  return std::string(text.substr(0, n)) + "...";
}

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class SceneError : public Error {
 public:
  SceneError(std::string file, std::string field, std::string value, const std::string& reason)
      : Error(file + (field.empty() ? "" : ": field '" + cut_for_message(field) + "'") +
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
