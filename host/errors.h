// Error types. Every error a user can cause says what to do about it; scene
// errors name the file, the field (a JSON path such as small.fills[0].count)
// and the offending value.
#pragma once

#include <stdexcept>
#include <string>

namespace hetsim {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class SceneError : public Error {
 public:
  SceneError(std::string file, std::string field, std::string value, const std::string& reason)
      : Error(file + (field.empty() ? "" : ": field '" + field + "'") + (value.empty() ? "" : " = " + value) +
              ": " + reason),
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
