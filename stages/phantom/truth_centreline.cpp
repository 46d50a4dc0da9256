#include "stages/phantom/truth_centreline.hpp"

#include <cmath>
#include <stdexcept>

namespace endoproto {

namespace {

CentrelineBranch sample_tube(const TubeCurve& t, double s_in, double s_out, double arc_at_s_in, double step) {
  CentrelineBranch b;
  const double len = s_out - s_in;
  if (len / step > 1e7) throw std::invalid_argument("truth-step: too small for this volume (over 10 million points)");
  const auto n = std::max<std::int64_t>(1, std::int64_t(std::ceil(len / step - 1e-9)));
  b.points.reserve(std::size_t(n + 1));
  for (std::int64_t i = 0; i <= n; ++i) {
    const double s = (i == n) ? s_out : s_in + len * double(i) / double(n);
    const CurveFrame f = t.frame(s);
    CentrelinePoint p;
    p.position_mm = f.position_mm;
    p.radius_mm = t.radius_mm(s);
    p.arc_mm = arc_at_s_in + (s - s_in);
    p.tangent = f.tangent.normalized();
    b.points.push_back(p);
  }
  return b;
}

}  // namespace

Centreline sample_truth_centreline(const PhantomDesign& d, const ImageGeometry& g, double step_mm) {
  if (!(step_mm > 0.0)) throw std::invalid_argument("truth-step: must be positive");
  Eigen::Vector3d lo, hi;
  g.world_bounds(lo, hi);
  Centreline c;
  double s_in = 0.0, s_out = 0.0;
  const TubeCurve& first = d.tubes.at(0);
  tube_inside_interval(first, lo, hi, s_in, s_out);
  CentrelineBranch trunk = sample_tube(first, s_in, s_out, 0.0, step_mm);
  const double trunk_length = s_out - s_in;
  c.nodes.push_back({trunk.points.front().position_mm, NodeKind::Source});
  if (!d.bifurcation) {
    c.nodes.push_back({trunk.points.back().position_mm, NodeKind::End});
    trunk.start_node = 0;
    trunk.end_node = 1;
    c.branches.push_back(std::move(trunk));
    return c;
  }
  c.nodes.push_back({d.bifurcation_mm, NodeKind::Bifurcation});
  trunk.start_node = 0;
  trunk.end_node = 1;
  c.branches.push_back(std::move(trunk));
  for (std::size_t i = 1; i < d.tubes.size(); ++i) {
    tube_inside_interval(d.tubes[i], lo, hi, s_in, s_out);
    if (s_in != 0.0) throw std::logic_error("phantom design: a branch starts outside the volume");
    CentrelineBranch b = sample_tube(d.tubes[i], s_in, s_out, trunk_length, step_mm);
    c.nodes.push_back({b.points.back().position_mm, NodeKind::End});
    b.start_node = 1;
    b.end_node = int(c.nodes.size()) - 1;
    c.branches.push_back(std::move(b));
  }
  return c;
}

}  // namespace endoproto
