#include "host/scene_json.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <utility>
#include <vector>

#include "host/errors.h"

namespace hetsim::scene_detail {
namespace {

// Appends v's compact JSON text to out, stopping once out holds more than
// `budget` characters. Every level writes a bracket before it descends, so
// the recursion is at most budget + 1 deep however deep v is (nlohmann's
// dump recurses once per level and overflows the stack on deep input).
void append_json(const json& v, std::string& out, std::size_t budget) {
  if (out.size() > budget) return;
  if (v.is_array()) {
    out += '[';
    bool first = true;
    for (const json& element : v) {
      if (out.size() > budget) return;
      if (!first) out += ',';
      first = false;
      append_json(element, out, budget);
    }
    out += ']';
  } else if (v.is_object()) {
    out += '{';
    bool first = true;
    for (const auto& item : v.items()) {
      if (out.size() > budget) return;
      if (!first) out += ',';
      first = false;
      out += json(item.key()).dump(-1, ' ', false, json::error_handler_t::replace);
      out += ':';
      append_json(item.value(), out, budget);
    }
    out += '}';
  } else {
    out += v.dump(-1, ' ', false, json::error_handler_t::replace);  // a scalar: no recursion
  }
}

}  // namespace

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

std::string fmt_count(std::uint64_t n) {  // 100000000 -> 100,000,000
  std::string digits = std::to_string(n), out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

std::string fmt_point(std::array<float, 2> p) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "[%g, %g]", double(p[0]), double(p[1]));
  return buf;
}

std::string value_text(const json& v) {
  std::string s;
  append_json(v, s, kMaxQuotedText);
  return cut_for_message(s);
}

std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }
std::string at(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

void Reader::fail(const std::string& path, const json* value, const std::string& reason) const {
  throw SceneError(source_, path, value ? value_text(*value) : "", reason);
}

const json& Reader::object(const json& v, const std::string& path, std::initializer_list<const char*> allowed) const {
  if (!v.is_object()) fail(path, &v, "must be an object");
  // Not a structured binding: clang before 16 cannot capture one in a lambda.
  for (const auto& item : v.items()) {
    const std::string& key = item.key();
    const json& child = item.value();
    bool known = std::any_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; });
    if (!known) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      fail(join(path, key), &child, "unknown field (expected one of: " + list + ")");
    }
  }
  return v;
}

float Reader::number(const json& v, const std::string& path, Rule rule) const {
  if (!v.is_number()) fail(path, &v, "must be a number");
  double x = v.get<double>();
  if (!std::isfinite(x)) fail(path, &v, "must be finite");
  // Too big, or so small it would silently become 0 (the first test keeps
  // the cast in range).
  if (std::fabs(x) > FLT_MAX || (x != 0 && static_cast<float>(x) == 0))
    fail(path, &v, "does not fit in a 32-bit float (nonzero magnitudes from 1.4e-45 to 3.4e+38)");
  float f = static_cast<float>(x);
  if (!rule.ok(f)) fail(path, &v, rule.reason);
  return f;
}

std::uint64_t Reader::integer(const json& v, const std::string& path, std::uint64_t lowest) const {
  bool ok = v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0);
  if (ok && v.get<std::uint64_t>() >= lowest) return v.get<std::uint64_t>();
  fail(path, &v,
       "must be an integer from " + std::to_string(lowest) + " to " +
           std::to_string(std::numeric_limits<std::uint64_t>::max()) + ", written without a fraction or exponent");
}

// The parser's events are followed to know the path of the repeated key.
json parse_json(const std::string& text, const std::string& source) {
  struct Open {  // a container being parsed, and where inside it we are
    bool is_array = false;
    std::size_t index = 0;        // arrays: the element being read
    std::string key;              // objects: the member being read
    std::set<std::string> keys;   // objects: members seen so far
  };
  std::vector<Open> open;
  auto path_of_open = [&] {
    std::string path;
    for (const Open& o : open) path = o.is_array ? at(path, o.index) : join(path, o.key);
    return path;
  };
  auto enter = [&](bool is_array) {
    // Refused before the tree gets deeper: copying, comparing or printing a
    // json recurses once per level.
    if (open.size() >= kMaxJsonDepth)
      throw SceneError(source, path_of_open(), "",
                       "nested more than " + std::to_string(kMaxJsonDepth) +
                           " arrays or objects deep (a scene needs at most 5)");
    open.emplace_back();
    open.back().is_array = is_array;
  };
  auto element_done = [&] {
    if (!open.empty() && open.back().is_array) ++open.back().index;
  };
  auto reject_duplicates = [&](int, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start: enter(false); break;
      case json::parse_event_t::array_start: enter(true); break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        open.pop_back();
        element_done();
        break;
      case json::parse_event_t::value: element_done(); break;
      case json::parse_event_t::key: {
        Open& top = open.back();
        top.key = parsed.get<std::string>();
        if (!top.keys.insert(top.key).second) {
          throw SceneError(source, path_of_open(), "", "given twice in one object (each field may appear only once)");
        }
        break;
      }
    }
    return true;
  };
  const auto without_tag = [](const json::exception& e) {
    // Drop nlohmann's "[json.exception.parse_error.101] " tag.
    std::string what = e.what();
    if (auto close = what.find("] "); what.starts_with("[json.exception.") && close != std::string::npos)
      what.erase(0, close + 2);
    return what;
  };
  try {
    return json::parse(text, reject_duplicates);
  } catch (const json::out_of_range& e) {
    // A number past a double (1e999): the parser stops on it, so the path
    // being read is its field's. Its message names the number, not where.
    throw SceneError(source, path_of_open(), "", "invalid JSON: " + without_tag(e) + " (past a 64-bit float)");
  } catch (const json::exception& e) {
    throw SceneError(source, "", "", "invalid JSON: " + without_tag(e));  // the message gives the line and column
  }
}

}  // namespace hetsim::scene_detail
