// The CLI conventions every mvg tool shares, for the one translation unit per
// tool that includes CLI11: usage errors print "error: ..." and exit 2,
// --help/--version exit 0, --quiet/--verbose set the verbosity, and the work
// runs through RunTool (data errors: "error: ..." and exit 1). The flag
// vocabulary is docs/cli.md (checked by tests/tools/cli_vocabulary_test.cc).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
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

// --threads N, 0 (the default everywhere) = every core (ResolveNumThreads).
inline CLI::Option* AddThreadsOption(CLI::App& app, int* threads, const std::string& what) {
  return app.add_option("--threads", *threads, "Threads, 0 = every core; " + what + "; output identical for any value")
      ->check(CLI::NonNegativeNumber);
}

template <typename Body>
int ParseAndRun(CLI::App& app, int argc, char** argv, const bool& quiet, const bool& verbose, Body&& body) {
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
