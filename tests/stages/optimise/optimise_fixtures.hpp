// Fixtures for the optimise tests: the analytic trajectories of the library, a centreline built
// from polylines, and the shared real data's paths.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "formats/centreline.hpp"
#include "stages/optimise/phantom_trajectories.hpp"

namespace endoproto::testing {

// A centreline of one branch per polyline (nodes rebuilt, radius 3 mm everywhere).
inline Centreline centreline_from(const std::vector<std::vector<Eigen::Vector3d>>& branches) {
  Centreline c;
  for (const auto& pts : branches) {
    CentrelineBranch b;
    for (const auto& x : pts) {
      CentrelinePoint cp;
      cp.position_mm = x;
      cp.radius_mm = 3.0;
      b.points.push_back(cp);
    }
    c.branches.push_back(std::move(b));
  }
  build_nodes(c);
  return c;
}

inline bool have_mpirun() { return std::filesystem::exists("/usr/bin/mpirun"); }

// mpirun as root, on this machine only, over shared memory.
inline std::string mpirun(const std::string& options) {
  return "OMPI_MCA_btl=self,vader OMPI_MCA_btl_vader_single_copy_mechanism=none OMPI_MCA_rmaps_base_oversubscribe=1 "
         "/usr/bin/mpirun --allow-run-as-root --bind-to none " +
         options + " ";
}

inline std::string shared_data(const std::string& name) {
  return std::string(ENDOPROTO_SHARED_DATA) + "/vmtk-aorta/" + name;
}

}  // namespace endoproto::testing
