// The CLI conventions every mvg tool shares, for the one translation unit per
// tool that includes CLI11: usage errors print "error: ..." and exit 2,
// --help/--version exit 0, --quiet/--verbose set the verbosity, and the work
// runs through RunTool (data errors: "error: ..." and exit 1).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>

#include "lib/util/progress.h"
#include "tools/tool_common.h"

namespace mvg {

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
