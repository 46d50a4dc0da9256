// A cohort of patients' ducts for endoproto-optimise --cases CASES.json: one design scored over
// every case. CASES.json (paths relative to its folder; unknown keys refused):
//   {"cases": [{"name": "s-tube", "centreline": "s.csv", "frame": "lps", "grid": "s.nrrd",
//               "target": [x, y, z] | "target_branch": 0, "target_tolerance_mm": 10,
//               "duct_motion": "breathing.json"}, ...]}
// name: default "case<i>", unique; frame: of a .vtp centreline without a SPACE tag (lps, ras);
// grid: level 3 (level 1 refuses it, level 2 reads none); duct_motion: level 3, the case's moving duct (formats/duct_motion.hpp; default
// the command line's --duct-motion, else a still duct); target: a point (LPS mm) or a branch index, default the end farthest from
// the source, as --target / --target-branch. The source is the centreline's.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "stages/optimise/trajectory.hpp"

namespace endoproto {

struct CohortCase {
  std::string name;
  std::filesystem::path centreline, grid;  // grid empty: none
  std::filesystem::path duct_motion;       // empty: none
  std::string frame = "lps";
  TrajectoryTarget target;
};

// How a design's fitness over the cases is formed: their mean, or the worst (the design must
// serve every patient).
enum class CohortAggregate { Mean, Worst };

// Reads and checks CASES.json: throws FormatError(path, field, ...) naming the field
// ("cases[1].centreline: file '...' does not exist", "cases: empty list", "cases[2].name:
// duplicate 's-tube'"). At most 10000 cases.
std::vector<CohortCase> read_cohort_cases(const std::filesystem::path& path);

}  // namespace endoproto
