// What every command line shares (the hetsim CLI, the demo, the
// benchmarks), over CLI11: whole numbers and enums checked before they are
// converted, with messages that name the option and the value; the run's
// enums take their names from host/modes.h's tables; help with each option's
// default; usage errors exit with status 2.
#pragma once

#include <CLI/CLI.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <string>

#include "host/errors.h"
#include "host/modes.h"

namespace hetsim::cli {

constexpr int kUsageStatus = 2;

// CLI11's help, with an option's default at the end of its description's
// first line ("steps to simulate (default 1000)") rather than glued to its
// value's name ("N=1000").
class Formatter : public CLI::Formatter {
 public:
  Formatter() { column_width(28); }
  std::string make_option_opts(const CLI::Option* opt) const override {
    return opt->get_type_size() == 0 || opt->get_type_name().empty() ? "" : " " + opt->get_type_name();
  }
  std::string make_option_desc(const CLI::Option* opt) const override {
    std::string text = opt->get_description();
    const std::string& d = opt->get_default_str();
    if (!d.empty()) text.insert(std::min(text.find('\n'), text.size()), " (default " + d + ")");
    return text;
  }
};

// The house style for an app and its subcommands: the formatter above, and a
// repeated option's last value wins (as the hand-written parsers did).
inline void style(CLI::App& app) {
  app.formatter(std::make_shared<Formatter>());
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
}

// A whole number in [min, max], checked on the text: "--steps: expects a
// whole number >= 0, got 'abc'" (the maximum is named only when exceeded;
// the text is cut as in every message, host/errors.h).
inline CLI::Validator whole_number(long long min, long long max = std::numeric_limits<long long>::max()) {
  return CLI::Validator(
      [min, max](std::string& text) -> std::string {
        long long value = 0;
        const char* end = text.data() + text.size();
        const auto [stop, error] = std::from_chars(text.data(), end, value);
        const bool whole = stop == end && error != std::errc::invalid_argument;
        if (whole && error == std::errc() && value >= min && value <= max) return "";
        const bool too_large = whole && (error == std::errc::result_out_of_range || value > max) && text[0] != '-';
        return "expects a whole number " +
               (too_large ? "from " + std::to_string(min) + " to " + std::to_string(max) : ">= " + std::to_string(min)) +
               ", got '" + cut_for_message(text) + "'";
      },
      "");
}

// A finite number in [min, max], checked on the text (from_chars would
// take "inf" and "nan").
inline CLI::Validator number_in(double min, double max) {
  return CLI::Validator(
      [min, max](std::string& text) -> std::string {
        double value = 0.0;
        const char* end = text.data() + text.size();
        const auto [stop, error] = std::from_chars(text.data(), end, value);
        if (error == std::errc() && stop == end && std::isfinite(value) && value >= min && value <= max) return "";
        return "expects a number from " + CLI::detail::to_string(min) + " to " + CLI::detail::to_string(max) +
               ", got '" + cut_for_message(text) + "'";
      },
      "");
}

// An integer option in [min, max] (by default at most what T holds), its
// current value shown as the default.
template <class T>
CLI::Option* add_count(CLI::App& app, const std::string& name, T& value, const std::string& help, T min,
                       T max = std::numeric_limits<T>::max()) {
  return app.add_option(name, value, help)
      ->type_name("N")
      ->check(whole_number(min, max))
      ->capture_default_str();
}

// "hetero|gpu|cpu|reference", from the enum's table.
template <class E>
std::string enum_names() {
  std::string out;
  for (const auto& [v, name] : EnumNames<E>::table) out += (out.empty() ? "" : "|") + std::string(name);
  return out;
}

// An option taking one of the enum's names (host/modes.h); a wrong one is
// refused with parse_enum's message: "--mode: unknown mode 'quantum'
// (expected hetero, gpu, cpu or reference)".
template <class E>
CLI::Option* add_enum(CLI::App& app, const std::string& name, E& value, const std::string& help) {
  const CLI::Validator known(
      [](std::string& text) -> std::string {
        try {
          parse_enum<E>(text);
          return "";
        } catch (const Error& e) {
          return e.what();
        }
      },
      "");
  return app.add_option_function<std::string>(name, [&value](const std::string& text) { value = parse_enum<E>(text); }, help)
      ->type_name(enum_names<E>())
      ->check(known)
      ->default_str(name_of(value));
}

// "hetsim run": the command the user typed, down to the subcommand parsed last.
inline std::string command_path(const CLI::App& app) {
  std::string path = app.get_name();
  for (const CLI::App* sub = &app; !sub->get_subcommands().empty();) {
    sub = sub->get_subcommands().front();
    path += " " + sub->get_name();
  }
  return path;
}

// "hetsim: MESSAGE (run 'hetsim run --help' for the options)", one line on
// stderr like every error; returns kUsageStatus.
inline int usage_error(const CLI::App& app, const std::string& message) {
  std::fprintf(stderr, "%s: %s (run '%s --help' for the options)\n", app.get_name().c_str(), message.c_str(),
               command_path(app).c_str());
  return kUsageStatus;
}

// Parses argv. --help: the help on stdout, returns 0. A usage error: see
// usage_error, returns kUsageStatus. Otherwise nullopt: go on.
inline std::optional<int> parse(CLI::App& app, int argc, const char* const* argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ExtrasError& e) {
    // CLI11's message ("...not expected: ARG ARG") quotes every extra
    // argument whole; each is cut here.
    const std::string text = e.what();
    const std::size_t colon = std::min(text.find(": "), text.size());
    std::string message = text.substr(0, colon + 1);
    std::istringstream args(text.substr(colon + 1));
    for (std::string arg; args >> arg;) message += " " + cut_for_message(arg);
    return usage_error(app, message);
  } catch (const CLI::ParseError& e) {
    return usage_error(app, e.what());
  }
  return std::nullopt;
}

}  // namespace hetsim::cli
