// The command-line contract shared by every endoproto-<stage> program:
//   --help       option table with defaults and units (CLI11), exit 0
//   --version    "endoproto-<stage> <version>", exit 0
//   bad flags    unknown options, missing or illegal values: one line on stderr, exit 2
//   failures     any error while running: "endoproto-<stage>: <one line>" on stderr, exit 1
//   --quiet      no progress output, even on a terminal
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace endoproto::cli {

enum ExitCode : int { kSuccess = 0, kFailure = 1, kUsage = 2 };

struct CommonFlags {
  bool quiet = false;
};

// Adds --version and --quiet to `app`.
void add_common_flags(CLI::App& app, CommonFlags& flags);

// Parses argv, then runs `body` and maps its outcome to the exit codes above.
int run(CLI::App& app, int argc, char** argv, const std::function<int()>& body);

// True when progress should be drawn on stderr: a terminal, and not --quiet.
bool show_progress(const CommonFlags& flags);

}  // namespace endoproto::cli
