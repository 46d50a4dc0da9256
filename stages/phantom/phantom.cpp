#include "stages/phantom/phantom.hpp"

#include "stages/phantom/phantom_render.hpp"
#include "stages/phantom/truth_centreline.hpp"
#include "stages/phantom/tube_distance.hpp"

namespace endoproto {

Phantom make_phantom(const PhantomParams& p) {
  validate_phantom_params(p);
  const ImageGeometry g = phantom_geometry(p);
  Phantom out;
  out.design = design_phantom(p, g);
  Eigen::Vector3d lo, hi;
  g.world_bounds(lo, hi);
  const TubeDistanceField field(out.design.tubes, lo, hi, partial_volume_band_mm(p));
  out.volume = render_phantom_volume(field, g, p);
  out.truth = sample_truth_centreline(out.design, g, p.truth_step_mm);
  return out;
}

}  // namespace endoproto
