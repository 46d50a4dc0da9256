#include "formats/centreline.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <string>
#include <unordered_map>
#include <utility>

#include <Eigen/Eigenvalues>

#include "formats/error.hpp"

namespace endoproto {

namespace {

// Segments shorter than this are repeated samples (VMTK writes some), not directions.
constexpr double kDegenerateSegment_mm = 1e-9;
// recompute_arc_and_tangents has no tolerance parameter; it attaches a branch that starts in the
// middle of another with the same tolerance build_nodes merges with by default.
constexpr double kDefaultAttachTolerance_mm = 1e-3;

bool node_ok(const Centreline& c, int n) { return n >= 0 && static_cast<std::size_t>(n) < c.nodes.size(); }

// Uniform hash grid over points, so that merging and attachment stay linear in the point count
// rather than quadratic in the branch count.
class PointGrid {
 public:
  explicit PointGrid(double tolerance_mm)
      : tolerance_(std::max(tolerance_mm, 0.0)), cell_(tolerance_mm > 0.0 ? tolerance_mm : 1.0) {}

  void insert(const Eigen::Vector3d& p, int id) { cells_[key(cell_of(p))].push_back({p, id}); }

  // Calls f(id, distance) for every inserted point within the tolerance of p.
  template <class F>
  void for_each_near(const Eigen::Vector3d& p, F&& f) const {
    const auto c = cell_of(p);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(key({c[0] + dx, c[1] + dy, c[2] + dz}));
          if (it == cells_.end()) continue;
          for (const auto& e : it->second) {
            const double d = (e.p - p).norm();
            if (d <= tolerance_) f(e.id, d);
          }
        }
  }

 private:
  struct Entry {
    Eigen::Vector3d p;
    int id;
  };
  using Cell = std::array<std::int64_t, 3>;

  Cell cell_of(const Eigen::Vector3d& p) const {
    Cell c{};
    for (int k = 0; k < 3; ++k) {
      // Clamped so that huge (but finite) coordinates cannot overflow the integer conversion.
      const double v = std::clamp(std::floor(p[k] / cell_), -1e15, 1e15);
      c[k] = static_cast<std::int64_t>(std::isfinite(v) ? v : 0.0);
    }
    return c;
  }
  static std::uint64_t key(const Cell& c) {
    std::uint64_t h = 1469598103934665603ull;
    for (auto v : c) h = (h ^ static_cast<std::uint64_t>(v)) * 1099511628211ull;
    return h;
  }

  double tolerance_;
  double cell_;
  std::unordered_map<std::uint64_t, std::vector<Entry>> cells_;
};

// For every branch, the nodes lying on one of its interior points (index 1..n-2): (node, index).
std::vector<std::vector<std::pair<int, std::size_t>>> interior_attachments(const Centreline& c,
                                                                           double tolerance_mm) {
  std::vector<std::vector<std::pair<int, std::size_t>>> out(c.branches.size());
  if (c.nodes.empty()) return out;
  PointGrid grid(tolerance_mm);
  for (std::size_t n = 0; n < c.nodes.size(); ++n) grid.insert(c.nodes[n].position_mm, static_cast<int>(n));
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    const auto& pts = c.branches[b].points;
    for (std::size_t i = 1; i + 1 < pts.size(); ++i) {
      int best = -1;
      double best_d = std::numeric_limits<double>::infinity();
      grid.for_each_near(pts[i].position_mm, [&](int id, double d) {
        if (d < best_d) {
          best = id;
          best_d = d;
        }
      });
      if (best >= 0) out[b].push_back({best, i});
    }
  }
  return out;
}

void compute_tangents(std::vector<CentrelinePoint>& pts) {
  const std::size_t n = pts.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = pts[i].position_mm;
    // Nearest distinct neighbours on either side, so repeated samples do not yield a zero
    // difference.
    std::size_t prev = i, next = i;
    for (std::size_t j = i; j-- > 0;)
      if ((pts[j].position_mm - p).norm() > kDegenerateSegment_mm) {
        prev = j;
        break;
      }
    for (std::size_t j = i + 1; j < n; ++j)
      if ((pts[j].position_mm - p).norm() > kDegenerateSegment_mm) {
        next = j;
        break;
      }
    const Eigen::Vector3d d = pts[next].position_mm - pts[prev].position_mm;
    const double len = d.norm();
    // A branch whose points all coincide has no direction; its tangents stay zero.
    pts[i].tangent = len > 0.0 ? Eigen::Vector3d(d / len) : Eigen::Vector3d::Zero();
  }
}

void compute_arc(std::vector<CentrelinePoint>& pts, double start_arc_mm) {
  double s = start_arc_mm;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (i > 0) s += (pts[i].position_mm - pts[i - 1].position_mm).norm();
    pts[i].arc_mm = s;
  }
}

void recompute(Centreline& c, double attach_tolerance_mm) {
  for (auto& b : c.branches) compute_tangents(b.points);

  const std::size_t nb = c.branches.size();
  std::vector<std::vector<int>> starting_at(c.nodes.size());
  for (std::size_t b = 0; b < nb; ++b)
    if (node_ok(c, c.branches[b].start_node)) starting_at[c.branches[b].start_node].push_back(static_cast<int>(b));
  const auto attachments = interior_attachments(c, attach_tolerance_mm);

  std::vector<double> node_arc(c.nodes.size(), std::numeric_limits<double>::quiet_NaN());
  std::vector<bool> done(nb, false);
  std::deque<int> ready;  // nodes whose arc is known and whose outgoing branches are pending
  auto settle = [&](int n, double arc) {
    if (node_ok(c, n) && std::isnan(node_arc[n])) {
      node_arc[n] = arc;
      ready.push_back(n);
    }
  };
  auto process = [&](std::size_t b, double start_arc) {
    auto& br = c.branches[b];
    done[b] = true;
    compute_arc(br.points, start_arc);
    if (br.points.empty()) return;
    settle(br.end_node, br.points.back().arc_mm);
    for (const auto& [n, i] : attachments[b]) settle(n, br.points[i].arc_mm);
  };
  auto drain = [&] {
    while (!ready.empty()) {
      const int n = ready.front();
      ready.pop_front();
      for (int b : starting_at[n])
        if (!done[b]) process(b, node_arc[n]);
    }
  };

  settle(c.source_node(), 0.0);
  drain();
  // Whatever the source cannot reach starts at 0, component by component, in branch order.
  for (std::size_t b = 0; b < nb; ++b) {
    if (done[b]) continue;
    const int s = c.branches[b].start_node;
    if (node_ok(c, s) && std::isnan(node_arc[s])) {
      settle(s, 0.0);
      drain();
    } else {
      process(b, node_ok(c, s) ? node_arc[s] : 0.0);
      drain();
    }
  }
}

void reverse_branch(CentrelineBranch& b) {
  std::reverse(b.points.begin(), b.points.end());
  std::swap(b.start_node, b.end_node);
}

}  // namespace

int Centreline::source_node() const {
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].kind == NodeKind::Source) return static_cast<int>(i);
  return -1;
}

std::size_t Centreline::point_count() const {
  std::size_t n = 0;
  for (const auto& b : branches) n += b.points.size();
  return n;
}

void recompute_arc_and_tangents(Centreline& c) { recompute(c, kDefaultAttachTolerance_mm); }

// Only branch END points are merged: the overlapping trunks of a raw VMTK centreline (several
// polylines repeating the same points from the source) therefore stay separate branches that share
// the Source node. A node met by exactly two branch ends is marked Bifurcation too: such a
// pass-through joint (a split file's branch boundary) is a place where the tree may be cut, and
// the simulator treats every non-Source, non-End node alike.
// Branches are re-oriented so that each runs away from the Source (a branch reached through its
// end node is reversed), which is what the arc and tangent conventions need.
void build_nodes(Centreline& c, double merge_tolerance_mm) {
  c.nodes.clear();
  PointGrid grid(merge_tolerance_mm);
  auto node_at = [&](const Eigen::Vector3d& p) {
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    grid.for_each_near(p, [&](int id, double d) {
      if (d < best_d) {
        best = id;
        best_d = d;
      }
    });
    if (best >= 0) return best;
    const int id = static_cast<int>(c.nodes.size());
    c.nodes.push_back({p, NodeKind::End});
    grid.insert(p, id);
    return id;
  };
  for (auto& b : c.branches) {
    if (b.points.empty()) {
      b.start_node = b.end_node = -1;
      continue;
    }
    b.start_node = node_at(b.points.front().position_mm);
    b.end_node = node_at(b.points.back().position_mm);
  }

  const int source = c.branches.empty() || c.branches[0].start_node < 0 ? -1 : c.branches[0].start_node;

  // Orientation: breadth-first from the source, then from each remaining component's first branch.
  const std::size_t nn = c.nodes.size(), nb = c.branches.size();
  std::vector<std::vector<int>> touching(nn);
  std::vector<int> ends(nn, 0);
  for (std::size_t b = 0; b < nb; ++b) {
    const auto& br = c.branches[b];
    if (br.start_node < 0) continue;
    touching[br.start_node].push_back(static_cast<int>(b));
    ++ends[br.start_node];
    if (br.end_node != br.start_node) touching[br.end_node].push_back(static_cast<int>(b));
    ++ends[br.end_node];
  }
  std::vector<bool> seen(nb, false);
  std::deque<int> queue;
  auto walk = [&](int root) {
    queue.push_back(root);
    while (!queue.empty()) {
      const int n = queue.front();
      queue.pop_front();
      for (int b : touching[n]) {
        if (seen[b]) continue;
        seen[b] = true;
        auto& br = c.branches[b];
        if (br.start_node != n) reverse_branch(br);
        queue.push_back(br.end_node);
      }
    }
  };
  if (source >= 0) walk(source);
  for (std::size_t b = 0; b < nb; ++b)
    if (!seen[b] && c.branches[b].start_node >= 0) walk(c.branches[b].start_node);

  // Kinds.
  std::vector<bool> on_interior(nn, false);
  const auto attachments = interior_attachments(c, merge_tolerance_mm);
  for (std::size_t b = 0; b < nb; ++b)
    for (const auto& [n, i] : attachments[b])
      if (c.branches[b].start_node != n && c.branches[b].end_node != n) on_interior[n] = true;
  for (std::size_t n = 0; n < nn; ++n) {
    auto& kind = c.nodes[n].kind;
    if (static_cast<int>(n) == source)
      kind = NodeKind::Source;
    else if (ends[n] >= 2 || on_interior[n])
      kind = NodeKind::Bifurcation;
    else
      kind = NodeKind::End;
  }

  recompute(c, merge_tolerance_mm);
}

void validate_centreline(const Centreline& c, std::string_view where) {
  auto finite = [](const Eigen::Vector3d& v) { return v.allFinite(); };
  int sources = 0;
  for (std::size_t n = 0; n < c.nodes.size(); ++n) {
    const std::string field = "nodes[" + std::to_string(n) + "]";
    if (!finite(c.nodes[n].position_mm)) fail(where, field + ".position", "not finite");
    const auto k = static_cast<int>(c.nodes[n].kind);
    if (k < 0 || k > static_cast<int>(NodeKind::End)) fail(where, field + ".kind", "unknown kind " + std::to_string(k));
    if (c.nodes[n].kind == NodeKind::Source) ++sources;
  }
  if (sources > 1) fail(where, "nodes", std::to_string(sources) + " Source nodes, expected at most one");
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    const auto& br = c.branches[b];
    const std::string field = "branches[" + std::to_string(b) + "]";
    if (br.points.size() < 2)
      fail(where, field + ".points", std::to_string(br.points.size()) + " points, expected at least 2");
    if (!node_ok(c, br.start_node))
      fail(where, field + ".start_node",
           std::to_string(br.start_node) + " out of range [0, " + std::to_string(c.nodes.size()) + ")");
    if (!node_ok(c, br.end_node))
      fail(where, field + ".end_node",
           std::to_string(br.end_node) + " out of range [0, " + std::to_string(c.nodes.size()) + ")");
    for (std::size_t i = 0; i < br.points.size(); ++i) {
      const auto& p = br.points[i];
      const std::string pf = field + ".points[" + std::to_string(i) + "]";
      if (!finite(p.position_mm)) fail(where, pf + ".position", "not finite");
      if (!std::isfinite(p.radius_mm)) fail(where, pf + ".radius_mm", "not finite");
      if (p.radius_mm < 0.0) fail(where, pf + ".radius_mm", "negative (" + std::to_string(p.radius_mm) + ")");
      if (!std::isfinite(p.arc_mm)) fail(where, pf + ".arc_mm", "not finite");
      if (!finite(p.tangent)) fail(where, pf + ".tangent", "not finite");
    }
  }
}

void convert_centreline_frame(Centreline& c, bool flip_xy) {
  if (!flip_xy) return;
  auto flip = [](Eigen::Vector3d& v) { v = Eigen::Vector3d(-v.x(), -v.y(), v.z()); };
  for (auto& n : c.nodes) flip(n.position_mm);
  for (auto& b : c.branches)
    for (auto& p : b.points) {
      flip(p.position_mm);
      flip(p.tangent);
    }
}

int source_branch_index(const Centreline& c) {
  const int src = c.source_node();
  if (src < 0) return -1;
  for (std::size_t b = 0; b < c.branches.size(); ++b)
    if (c.branches[b].start_node == src && !c.branches[b].points.empty()) return static_cast<int>(b);
  return -1;
}

std::optional<CentrelineEntry> centreline_entry(const Centreline& c) {
  const int b = source_branch_index(c);
  if (b < 0) return std::nullopt;
  const CentrelineBranch& br = c.branches[static_cast<std::size_t>(b)];
  CentrelineEntry e;
  e.branch = b;
  e.source_mm = br.points.front().position_mm;
  e.axis = branch_start_axis(br);
  e.span_mm = branch_start_span_mm(br);
  if (!(e.axis.norm() > 0.5)) return std::nullopt;
  return e;
}

double branch_start_span_mm(const CentrelineBranch& branch) {
  return branch.points.empty() ? 2.0 : std::max(2.0, 2.0 * branch.points.front().radius_mm);
}

Eigen::Vector3d branch_start_axis(const CentrelineBranch& branch) {
  const auto& pts = branch.points;
  if (pts.empty()) return Eigen::Vector3d::Zero();
  const double span_mm = branch_start_span_mm(branch);
  const double arc0 = pts.front().arc_mm;
  std::size_t n = 1;
  while (n < pts.size() && pts[n].arc_mm - arc0 <= span_mm) ++n;
  if (n < 2) {
    const Eigen::Vector3d t = pts.front().tangent;
    return t.norm() > 0.5 ? Eigen::Vector3d(t.normalized()) : Eigen::Vector3d::Zero();
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) mean += pts[i].position_mm;
  mean /= static_cast<double>(n);
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = pts[i].position_mm - mean;
    scatter.noalias() += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  Eigen::Vector3d axis = eig.eigenvectors().col(2);
  const Eigen::Vector3d chord = pts[n - 1].position_mm - pts.front().position_mm;
  if (!(chord.norm() > 0.0)) return Eigen::Vector3d::Zero();
  if (axis.dot(chord) < 0.0) axis = -axis;
  return axis.normalized();
}

}  // namespace endoproto
