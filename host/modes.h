// The run's choices, each enum with one table of names: every printer and
// parser (the CLI, the demo, the benchmarks, --report) uses the same words.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <utility>

#include "host/errors.h"

namespace hetsim {

// hetero: small particles on the OpenCL device, large on the oneTBB pool,
//         concurrently (the default);
// gpu:    the small pipeline on the device, large particles on the host;
// cpu:    everything on the oneTBB pool;
// reference: the single-threaded oracle.
enum class Mode { hetero, gpu, cpu, reference };
// shared: zero-copy buffers mapped into host memory; copy: device-only
// buffers, with explicit reads after sync 1 and an explicit write of the
// external force before sync 2.
enum class MemoryMode { shared, copy };
// Z-order sorting of the small particles on the CPU threads.
enum class SortMode { off, incremental, full };
enum class Group { small, large };

template <class E>
struct EnumNames;  // static constexpr std::array<std::pair<E, const char*>, N> table; what

template <>
struct EnumNames<Mode> {
  static constexpr const char* what = "mode";
  static constexpr std::array table{std::pair{Mode::hetero, "hetero"}, std::pair{Mode::gpu, "gpu"},
                                    std::pair{Mode::cpu, "cpu"}, std::pair{Mode::reference, "reference"}};
};
template <>
struct EnumNames<MemoryMode> {
  static constexpr const char* what = "memory mode";
  static constexpr std::array table{std::pair{MemoryMode::shared, "shared"}, std::pair{MemoryMode::copy, "copy"}};
};
template <>
struct EnumNames<SortMode> {
  static constexpr const char* what = "sort mode";
  static constexpr std::array table{std::pair{SortMode::off, "off"}, std::pair{SortMode::incremental, "incremental"},
                                    std::pair{SortMode::full, "full"}};
};
template <>
struct EnumNames<Group> {
  static constexpr const char* what = "group";
  static constexpr std::array table{std::pair{Group::small, "small"}, std::pair{Group::large, "large"}};
};

template <class E>
constexpr const char* name_of(E value) {
  for (const auto& [v, name] : EnumNames<E>::table)
    if (v == value) return name;
  return "?";
}

// "a, b or c": the choices, for usage text and errors.
template <class E>
std::string choices_of() {
  std::string out;
  const auto& table = EnumNames<E>::table;
  for (std::size_t k = 0; k < table.size(); ++k) {
    if (k > 0) out += k + 1 == table.size() ? " or " : ", ";
    out += table[k].second;
  }
  return out;
}

// Throws Error naming the choices.
template <class E>
E parse_enum(std::string_view text) {
  for (const auto& [v, name] : EnumNames<E>::table)
    if (text == name) return v;
  throw Error("unknown " + std::string(EnumNames<E>::what) + " '" + cut_for_message(text) + "' (expected " +
              choices_of<E>() + ")");
}

inline const char* mode_name(Mode mode) { return name_of(mode); }
inline const char* memory_mode_name(MemoryMode mode) { return name_of(mode); }
inline const char* sort_mode_name(SortMode mode) { return name_of(mode); }
inline const char* group_name(Group group) { return name_of(group); }
inline Mode parse_mode(std::string_view text) { return parse_enum<Mode>(text); }

}  // namespace hetsim
