// The command-line contract shared by every endoproto-<stage> program:
//   --help       option table with defaults and units (CLI11), exit 0
//   --version    "endoproto-<stage> <version>", exit 0
//   bad flags    unknown options, missing or illegal values: one line on stderr, exit 2
//   failures     any error while running: "endoproto-<stage>: <one line>" on stderr, exit 1
//   --quiet      no progress output, even on a terminal
//   --log-json   machine-readable events, one JSON object per line, appended to a file:
//                  {"event":"start","program":..,"version":..,"argv":[..],"time_utc":..}
//                  {"event":"progress","step":..,"fraction":..,"elapsed_s":..}  (steps >= 10%)
//                  {"event":"output","kind":..,"path":..}
//                  {"event":"end","exit_code":..,"wall_time_s":..[,"error":..]}
//                The file is a log, not an artefact: it is appended to as the run goes, so that
//                a killed run still leaves its last events.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace endoproto::cli {

enum ExitCode : int { kSuccess = 0, kFailure = 1, kUsage = 2 };

// Thrown by a program's body for an illegal value or combination of flags found after parsing:
// run() reports it like a parse error (exit 2).
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct CommonFlags {
  bool quiet = false;
  std::string log_json;  // path of the event log, empty = none
};

// Adds --version, --quiet and --log-json to `app`; `flags` must outlive run().
void add_common_flags(CLI::App& app, CommonFlags& flags);

// Parses argv, then runs `body` and maps its outcome to the exit codes above, logging the start
// and end events when --log-json was given.
int run(CLI::App& app, int argc, char** argv, const std::function<int()>& body);

// True when progress should be drawn on stderr: a terminal, and not --quiet.
bool show_progress(const CommonFlags& flags);

// Adds --series to a program that reads a volume: which DICOM series of a folder holding several
// to read (VolumeReadOptions::dicom_series).
void add_series_flag(CLI::App& app, std::string& series);

// Appends one event to the --log-json file (no-op without it). `fields` must be a JSON object.
void log_event(std::string_view event, nlohmann::json fields = nlohmann::json::object());

// Progress of a run made of named steps, each going from fraction 0 to 1: drawn on a terminal for
// steps that last more than a second (quiet otherwise), logged as events every 10%.
class StepProgress {
 public:
  StepProgress(std::string label, const CommonFlags& flags);
  ~StepProgress();
  StepProgress(const StepProgress&) = delete;
  StepProgress& operator=(const StepProgress&) = delete;

  // `detail` follows the bar on the terminal ("12/40 frames", the best fitness so far).
  void operator()(std::string_view step, double fraction, std::string_view detail = {});
  // Ends the current line on the terminal (before an error message, say).
  void finish();

 private:
  using Clock = std::chrono::steady_clock;
  std::string label_;
  bool draw_;
  std::string step_;
  Clock::time_point start_{}, last_draw_{};
  double last_logged_ = -1.0;
  bool shown_ = false;
};

}  // namespace endoproto::cli
