#include "stages/common/cli_main.hpp"
#include "formats/error.hpp"
#include "stages/common/memory_limit.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>

#ifndef ENDOPROTO_VERSION
#define ENDOPROTO_VERSION "0.0.0"
#endif

namespace endoproto::cli {

namespace {

// One program runs one App: the log belongs to the process.
CommonFlags* g_flags = nullptr;
std::ofstream g_log;

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

}  // namespace

void add_common_flags(CLI::App& app, CommonFlags& flags) {
  g_flags = &flags;
  app.set_version_flag("--version", std::string(app.get_name()) + " " + ENDOPROTO_VERSION);
  app.add_flag("--quiet", flags.quiet, "No progress output");
  app.add_option("--log-json", flags.log_json,
                 "Append machine-readable events (start, progress, outputs, end), one JSON object per line, to this file");
  add_memory_limit_flag(app);
}

void add_series_flag(CLI::App& app, std::string& series) {
  app.add_option("--series", series,
                 "DICOM folder holding several series: the one to read, by SeriesInstanceUID, SeriesNumber or "
                 "SeriesDescription (without it such a folder is refused with a list of its series)");
}

void log_event(std::string_view event, nlohmann::json fields) {
  if (!g_log.is_open()) return;
  nlohmann::json line = {{"event", std::string(event)}};
  for (auto it = fields.begin(); it != fields.end(); ++it) line[it.key()] = it.value();
  g_log << line.dump() << '\n';
  g_log.flush();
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
  if (g_flags != nullptr && !g_flags->log_json.empty()) {
    g_log.open(g_flags->log_json, std::ios::app);
    if (!g_log) {
      std::cerr << app.get_name() << ": " << g_flags->log_json << ": --log-json: cannot open for writing\n";
      return kUsage;
    }
    nlohmann::json args = nlohmann::json::array();
    for (int i = 0; i < argc; ++i) args.push_back(argv[i]);
    log_event("start", {{"program", app.get_name()}, {"version", ENDOPROTO_VERSION}, {"argv", args},
                        {"time_utc", utc_now()}});
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  try {
    const int code = body();
    log_event("end", {{"exit_code", code}, {"wall_time_s", wall()}});
    return code;
  } catch (const UsageError& e) {
    std::cerr << app.get_name() << ": " << e.what() << " (see --help)\n";
    log_event("end", {{"exit_code", int(kUsage)}, {"wall_time_s", wall()}, {"error", e.what()}});
    return kUsage;
  } catch (const std::exception& e) {
    std::cerr << app.get_name() << ": " << e.what() << "\n";
    if (const auto* f = dynamic_cast<const FormatError*>(&e)) std::cerr << f->detail();
    log_event("end", {{"exit_code", int(kFailure)}, {"wall_time_s", wall()}, {"error", e.what()}});
    return kFailure;
  }
}

bool show_progress(const CommonFlags& flags) { return !flags.quiet && ::isatty(STDERR_FILENO); }

StepProgress::StepProgress(std::string label, const CommonFlags& flags)
    : label_(std::move(label)), draw_(show_progress(flags)) {}

StepProgress::~StepProgress() { finish(); }

void StepProgress::operator()(std::string_view step, double fraction, std::string_view detail) {
  const auto now = Clock::now();
  if (step != step_) {
    finish();
    step_ = std::string(step);
    start_ = now;
    last_logged_ = -1.0;
  }
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  if (fraction >= 1.0 || fraction >= last_logged_ + 0.1) {
    last_logged_ = fraction;
    log_event("progress", {{"step", step_}, {"fraction", std::min(fraction, 1.0)}, {"elapsed_s", elapsed}});
  }
  if (!draw_) return;
  // "\x1b[K" clears the rest of the line: a shorter line would leave the end of the previous one.
  const std::string tail = detail.empty() ? "" : "  " + std::string(detail);
  if (fraction >= 1.0) {
    if (shown_)
      std::fprintf(stderr, "\r%s: %-14s done in %.1f s%s\x1b[K\n", label_.c_str(), step_.c_str(), elapsed,
                   tail.c_str());
    shown_ = false;
    return;
  }
  if (elapsed < 1.0 || std::chrono::duration<double>(now - last_draw_).count() < 0.2) return;
  last_draw_ = now;
  shown_ = true;
  const int width = 30, filled = static_cast<int>(fraction * width + 0.5);
  std::fprintf(stderr, "\r%s: %-14s [%.*s%*s] %3.0f%%%s\x1b[K", label_.c_str(), step_.c_str(), filled,
               "##############################", width - filled, "", 100.0 * fraction, tail.c_str());
  std::fflush(stderr);
}

void StepProgress::finish() {
  if (shown_) std::fprintf(stderr, "\n");
  shown_ = false;
}

}  // namespace endoproto::cli
