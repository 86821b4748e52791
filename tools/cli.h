// The CLI conventions every mvg tool shares, for the one translation unit per
// tool that includes CLI11: usage errors print "error: ..." and exit 2,
// --help/--version exit 0, --quiet/--verbose set the verbosity, and the work
// runs through RunTool (data errors: "error: ..." and exit 1). The flag
// vocabulary is docs/cli.md (checked by tests/tools/cli_vocabulary_test.cc).
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "lib/util/progress.h"
#include "tools/tool_common.h"

namespace mvg {

// The footer (examples), --version, and every option's help showing its
// default as captured from the variable it is bound to: options bind to the
// fields of the lib/ options structs, so each default lives once, there.
inline void SetUpApp(CLI::App& app, const std::string& tool, const std::string& footer) {
  app.footer(footer);
  app.set_version_flag("--version", tool + " " + MVG_VERSION);
  app.option_defaults()->always_capture_default();
}

// -q,--quiet and -v,--verbose.
inline void AddVerbosityFlags(CLI::App& app, bool* quiet, bool* verbose, const std::string& verbose_help) {
  app.add_flag("-q,--quiet", *quiet, "Print nothing but errors on stderr");
  app.add_flag("-v,--verbose", *verbose, verbose_help);
}

// The names of an enum's values on the command line.
template <typename Enum>
using EnumNames = std::vector<std::pair<std::string, Enum>>;

template <typename Enum>
std::string EnumName(const EnumNames<Enum>& names, Enum value) {
  for (const auto& [name, named] : names) {
    if (named == value) return name;
  }
  return "?";
}

// --flag NAME bound to an enum field of an options struct: the allowed names,
// and the default shown from the field's value.
template <typename Enum>
CLI::Option* AddEnumOption(CLI::App& app, const std::string& flag, Enum* field, const EnumNames<Enum>& names,
                           const std::string& help) {
  std::vector<std::string> allowed;
  for (const auto& entry : names) allowed.push_back(entry.first);
  return app
      .add_option_function<std::string>(
          flag,
          [field, names](const std::string& text) {
            for (const auto& [name, value] : names) {
              if (name == text) *field = value;
            }
          },
          help)
      ->check(CLI::IsMember(allowed))
      ->default_str(EnumName(names, *field));
}

// Numeric option checks that, unlike CLI::Range and CLI::NonNegativeNumber,
// refuse NaN and infinity and print their bounds as written ("must be in
// [0, 100], got 'nan'"), not as 309-digit numbers.
inline std::string CheckNumber(const std::string& text, double min, double max, const std::string& what) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) return "must be a number " + what + ", got '" + text + "'";
  if (!std::isfinite(value) || value < min || value > max) return "must be " + what + ", got '" + text + "'";
  return "";
}
inline std::string FormatBound(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.10g", value);
  return text;
}
inline CLI::Validator Within(double min, double max) {
  const std::string what = "in [" + FormatBound(min) + ", " + FormatBound(max) + "]";
  return CLI::Validator([=](std::string& text) { return CheckNumber(text, min, max, what); }, what);
}
inline CLI::Validator AtLeast(double min, const std::string& what = "") {
  // Words, not ">=": help lines read "INT:at least 0=0", and "=" ends the
  // type in the vocabulary test's parse of them.
  const std::string description = what.empty() ? "at least " + FormatBound(min) : what;
  return CLI::Validator(
      [=](std::string& text) { return CheckNumber(text, min, std::numeric_limits<double>::max(), description); },
      description);
}
inline CLI::Validator Positive() {
  return CLI::Validator(
      [](std::string& text) {
        const std::string problem = CheckNumber(text, 0, std::numeric_limits<double>::max(), "> 0");
        return problem.empty() && std::strtod(text.c_str(), nullptr) == 0 ? "must be > 0, got '" + text + "'" : problem;
      },
      "> 0");
}

// --threads N, 0 (the default everywhere) = every core (ResolveNumThreads).
inline CLI::Option* AddThreadsOption(CLI::App& app, int* threads, const std::string& what) {
  return app.add_option("--threads", *threads, "Threads, 0 = every core; " + what + "; output identical for any value")
      ->check(AtLeast(0));
}

// Every floating-point option of `app` and its subcommands refuses NaN and
// infinity at parse time (no threshold, size or sigma means anything there;
// a lib Check() would say "must be > 0 (got inf)").
inline void RefuseNonFiniteNumbers(CLI::App& app) {
  const CLI::Validator finite(
      [](std::string& text) -> std::string {
        char* end = nullptr;
        const double value = std::strtod(text.c_str(), &end);
        if (end == text.c_str() + text.size() && !text.empty() && !std::isfinite(value)) {
          return "must be a finite number, got '" + text + "'";
        }
        return "";
      },
      "");
  for (CLI::Option* option : app.get_options()) {
    if (option->get_type_name().rfind("FLOAT", 0) == 0) option->check(finite);
  }
  for (CLI::App* subcommand : app.get_subcommands([](CLI::App*) { return true; })) RefuseNonFiniteNumbers(*subcommand);
}

template <typename Body>
int ParseAndRun(CLI::App& app, int argc, char** argv, const bool& quiet, const bool& verbose, Body&& body) {
  RefuseNonFiniteNumbers(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() != 0) std::fprintf(stderr, "error: ");
    return app.exit(e) == 0 ? 0 : 2;
  }
  SetVerbosity(quiet ? 0 : verbose ? 2 : 1);
  return RunTool(std::forward<Body>(body));
}

}  // namespace mvg
