#include "stages/common/cli_main.hpp"

#include <unistd.h>

#include <cstdio>
#include <iostream>

#ifndef ENDOPROTO_VERSION
#define ENDOPROTO_VERSION "0.0.0"
#endif

namespace endoproto::cli {

void add_common_flags(CLI::App& app, CommonFlags& flags) {
  app.set_version_flag("--version", std::string(app.get_name()) + " " + ENDOPROTO_VERSION);
  app.add_flag("--quiet", flags.quiet, "No progress output");
}

int run(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << app.get_name() << ": " << e.what() << " (see --help)\n";
    return kUsage;
  }
  try {
    return body();
  } catch (const std::exception& e) {
    std::cerr << app.get_name() << ": " << e.what() << "\n";
    return kFailure;
  }
}

bool show_progress(const CommonFlags& flags) { return !flags.quiet && ::isatty(STDERR_FILENO); }

}  // namespace endoproto::cli
