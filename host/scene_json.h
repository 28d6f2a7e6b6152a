// The JSON rule reader of scene files (docs/scenes.md): value rules, typed
// and path-aware access to the JSON tree whose every failure is a SceneError
// naming the file, the field path and the value, and a parser that rejects
// a field given twice. Internal to scene loading (host/scene.cpp,
// host/scene_fills.cpp).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

namespace hetsim::scene_detail {

using nlohmann::json;

// Text for messages.
std::string fmt(double x);                      // %g
std::string fmt_count(std::uint64_t n);         // 100000000 -> 100,000,000
std::string fmt_point(std::array<float, 2> p);  // [x, y]
// The offending value as JSON text, cut short so one huge array cannot flood
// the message (without splitting a UTF-8 sequence).
std::string value_text(const json& v);
// Field paths: join("small", "radius") is small.radius, at("walls", 2) is walls[2].
std::string join(const std::string& path, const std::string& key);
std::string at(const std::string& path, std::size_t i);

// ---------------------------------------------------------------------------
// Value rules: a predicate and the words that tell the user what is allowed.

struct Rule {
  bool (*ok)(double);
  const char* reason;
};
constexpr Rule kAnyNumber{[](double) { return true; }, ""};
constexpr Rule kPositive{[](double x) { return x > 0; }, "must be > 0"};
constexpr Rule kNonNegative{[](double x) { return x >= 0; }, "must be >= 0"};
constexpr Rule kUnitClosed{[](double x) { return x >= 0 && x <= 1; }, "must be in [0, 1]"};
constexpr Rule kUnitHalfOpen{[](double x) { return x >= 0 && x < 1; }, "must be in [0, 1)"};

// Typed, path-aware access to the JSON tree. Every failure names the file,
// the field path and the value.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& path, const json* value, const std::string& reason) const;

  // An object whose keys all come from `allowed`.
  const json& object(const json& v, const std::string& path, std::initializer_list<const char*> allowed) const;

  // nullptr when the object has no such key.
  static const json* find(const json& obj, const char* key) {
    auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  const json& require(const json& obj, const std::string& path, const char* key) const {
    const json* v = find(obj, key);
    if (!v) fail(join(path, key), nullptr, "missing (required)");
    return *v;
  }

  const json& array(const json& v, const std::string& path, const char* what) const {
    if (!v.is_array()) fail(path, &v, std::string("must be an array of ") + what);
    return v;
  }

  // A finite number that fits in a float, obeying `rule`.
  float number(const json& v, const std::string& path, Rule rule = kAnyNumber) const;

  float required_number(const json& obj, const std::string& path, const char* key, Rule rule) const {
    return number(require(obj, path, key), join(path, key), rule);
  }

  float optional_number(const json& obj, const std::string& path, const char* key, float fallback, Rule rule) const {
    const json* v = find(obj, key);
    return v ? number(*v, join(path, key), rule) : fallback;
  }

  // Exactly N numbers, e.g. a point [x, y]; `what` names the entries.
  template <std::size_t N>
  std::array<float, N> numbers(const json& v, const std::string& path, const char* what) const {
    if (!v.is_array() || v.size() != N) fail(path, &v, "must be an array of " + std::to_string(N) + " numbers " + what);
    std::array<float, N> out{};
    for (std::size_t i = 0; i < N; ++i) out[i] = number(v[i], at(path, i));
    return out;
  }

  std::array<float, 2> optional_point(const json& obj, const std::string& path, const char* key) const {
    const json* v = find(obj, key);
    return v ? numbers<2>(*v, join(path, key), "[x, y]") : std::array<float, 2>{0.0f, 0.0f};
  }

  // A JSON integer (no fraction or exponent) in [lowest, 2^64 - 1]. nlohmann
  // reads integers beyond 64 bits as floats, so one message covers both.
  std::uint64_t integer(const json& v, const std::string& path, std::uint64_t lowest) const;

 private:
  std::string source_;
};

// Deepest nesting of arrays and objects a scene file may have (docs/scenes.md,
// "Errors"); a scene needs 5 (small.fills[i].rect).
constexpr std::size_t kMaxJsonDepth = 64;

// nlohmann keeps the last of two equal keys without a word; a scene with a
// field given twice is almost always a mistake, so this rejects it, and
// nesting deeper than kMaxJsonDepth. Any parse error is a SceneError naming
// `source`.
json parse_json(const std::string& text, const std::string& source);

}  // namespace hetsim::scene_detail
