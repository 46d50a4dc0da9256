// DuctMotion: how the duct's wall moves over a simulated run (breathing, heartbeat, the phases of
// a 4D CT), read from an endoproto-duct-motion JSON file. Frames: LPS, mm; times in s from the
// run's start (t = 0 is the duct as imaged, the grid the run is given, unless a grid sequence
// replaces it).
//
//   {"format": "endoproto-duct-motion", "version": 1,
//    "breathing": {"axis": [0, 0, 1], "amplitude_mm": 8, "period_s": 4,
//                  "phase_rad": 0, "drift_mm_s": 0},
//    "pulsation": {"fraction": 0.08, "period_s": 1, "phase_rad": 0},
//    "grid_sequence": {"repeat": "periodic", "period_s": 1,
//                      "frames": [{"time_s": 0, "grid": "phase-00.mha"}, ...]}}
//
// - breathing: the whole duct is displaced rigidly along `axis` (any non-zero LPS vector, made
//   unit) by o(t) = axis (amplitude sin(2 pi t / period + phase) + drift t); the distance field
//   is phi(p - o(t)).
// - pulsation: the lumen's radius changes by the fraction s(t) = fraction sin(2 pi t / period +
//   phase) of its local radius R(p): phi(p) - s(t) R(p), so the wall moves radially (outwards
//   while s grows).
// - grid_sequence: distance grids (on one geometry) at increasing times, interpolated linearly
//   in time, exact at their own times; "clamp" holds the first before its time and the last
//   after, "periodic" repeats them with period_s (every time in [t_0, t_0 + period_s)), the last
//   frame blending into the first. Grid paths are relative to the JSON file's folder.
// Breathing combines with either of the others (the deformed duct is then displaced); pulsation
// and a grid sequence exclude each other (a sequence carries its own shapes).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "formats/distance_grid.hpp"

namespace endoproto {

struct BreathingMotion {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // unit, LPS
  double amplitude_mm = 0.0;
  double period_s = 1.0;
  double phase_rad = 0.0;
  double drift_mm_s = 0.0;  // along the axis

  Eigen::Vector3d offset_mm(double t_s) const;
  Eigen::Vector3d velocity_mm_s(double t_s) const;
};

struct PulsationMotion {
  double fraction = 0.0;  // of the local radius, in [0, 1)
  double period_s = 1.0;
  double phase_rad = 0.0;

  double scale(double t_s) const;       // s(t), dimensionless
  double scale_rate(double t_s) const;  // ds/dt, 1/s
};

struct GridSequenceMotion {
  bool periodic = false;
  double period_s = 0.0;             // periodic only
  std::vector<double> time_s;        // increasing
  std::vector<std::filesystem::path> paths;  // as resolved from the file's folder
  std::vector<DistanceGrid> grids;   // one per time, all on one geometry

  // The frames that bracket t: phi(t) = (1 - w) grids[i] + w grids[j], dphi/dt = w_rate
  // (grids[j] - grids[i]); w = 0 exactly at a frame's own time.
  struct Bracket {
    std::size_t i = 0, j = 0;
    double w = 0.0, w_rate_per_s = 0.0;
  };
  Bracket bracket(double t_s) const;
};

struct DuctMotion {
  std::optional<BreathingMotion> breathing;
  std::optional<PulsationMotion> pulsation;
  std::optional<GridSequenceMotion> grid_sequence;
  std::string where;  // the file it came from, for messages
};

// Parses and validates (where names the file): unknown or duplicated keys, a missing or wrong
// format or version, non-finite numbers, periods <= 0, a zero axis, a fraction outside [0, 1),
// frames out of order, more than kMaxMotionFrames frames, a grid of another geometry than the
// first. Grid paths are resolved against `folder`; with read_grids the grids are read.
inline constexpr int kMaxMotionFrames = 64;
DuctMotion parse_duct_motion(std::string_view json_text, std::string_view where,
                             const std::filesystem::path& folder, bool read_grids = true);
DuctMotion read_duct_motion(const std::filesystem::path& path);

// The motion as canonical JSON text (grids by their resolved paths), for reports.
std::string duct_motion_json_text(const DuctMotion& m);

}  // namespace endoproto
