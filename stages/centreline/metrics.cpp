#include "stages/centreline/metrics.hpp"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

namespace endoproto {

namespace {

struct Sample {
  Eigen::Vector3d p;
  double radius;
};

// Points every `step` mm along each branch (ends included), radius linear between vertices.
std::vector<Sample> resample_curve(const Centreline& c, double step) {
  std::vector<Sample> out;
  for (const CentrelineBranch& b : c.branches) {
    if (b.points.empty()) continue;
    if (b.points.size() == 1) {
      out.push_back({b.points[0].position_mm, b.points[0].radius_mm});
      continue;
    }
    std::vector<double> arcs(b.points.size(), 0.0);
    for (std::size_t i = 1; i < b.points.size(); ++i)
      arcs[i] = arcs[i - 1] + (b.points[i].position_mm - b.points[i - 1].position_mm).norm();
    const double length = arcs.back();
    const long n = std::max(1L, static_cast<long>(std::ceil(length / step)));
    std::size_t seg = 0;
    for (long k = 0; k <= n; ++k) {
      const double s = length * double(k) / double(n);
      while (seg + 2 < b.points.size() && arcs[seg + 1] < s) ++seg;
      const double l = arcs[seg + 1] - arcs[seg];
      const double t = l > 0.0 ? std::clamp((s - arcs[seg]) / l, 0.0, 1.0) : 0.0;
      const CentrelinePoint &a = b.points[seg], &z = b.points[seg + 1];
      out.push_back({a.position_mm + t * (z.position_mm - a.position_mm),
                     a.radius_mm + t * (z.radius_mm - a.radius_mm)});
    }
  }
  return out;
}

struct Nearest {
  double distance = std::numeric_limits<double>::infinity();
  double radius = 0.0;         // target's radius at the nearest point
  int branch = -1, segment = -1;
  double t = 0.0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
};

// Exact nearest point on a centreline's polylines: a kd-tree over points resampled every `h` mm
// gives candidates (any point of the polyline is within h/2 of a sample on its own segment, so
// the nearest segment owns a sample within d0 + h/2 of the query, d0 the nearest sample's
// distance), then exact point-to-segment distances.
class PolylineIndex {
 public:
  PolylineIndex(const Centreline& c, double h) : c_(c), h_(h), cloud_(new pcl::PointCloud<pcl::PointXYZ>) {
    for (std::size_t b = 0; b < c.branches.size(); ++b) {
      const auto& pts = c.branches[b].points;
      if (pts.empty()) continue;
      if (pts.size() == 1) {
        add(pts[0].position_mm, int(b), 0);
        continue;
      }
      for (std::size_t s = 0; s + 1 < pts.size(); ++s) {
        const Eigen::Vector3d a = pts[s].position_mm, z = pts[s + 1].position_mm;
        const int n = std::max(1, static_cast<int>(std::ceil((z - a).norm() / h)));
        for (int k = 0; k <= n; ++k) add(a + (double(k) / n) * (z - a), int(b), int(s));
      }
    }
    if (!cloud_->empty()) tree_.setInputCloud(cloud_);
  }

  bool empty() const { return cloud_->empty(); }

  Nearest query(const Eigen::Vector3d& q) const {
    Nearest best;
    if (cloud_->empty()) return best;
    const pcl::PointXYZ pq(float(q.x()), float(q.y()), float(q.z()));
    std::vector<int> idx;
    std::vector<float> d2;
    if (tree_.nearestKSearch(pq, 1, idx, d2) < 1) return best;
    // float coordinates: widen the search by their rounding as well.
    const double d0 = (q - at(idx[0])).norm();
    const double r = d0 + 0.5 * h_ + 1e-4 * (1.0 + q.cwiseAbs().maxCoeff());
    idx.clear();
    d2.clear();
    tree_.radiusSearch(pq, r, idx, d2);
    if (idx.empty()) idx.push_back(nearest_fallback(q));
    for (const int i : idx) {
      const int b = owner_[i].first, s = owner_[i].second;
      for (int ds = -1; ds <= 1; ++ds) test(q, b, s + ds, best);
    }
    return best;
  }

 private:
  void add(const Eigen::Vector3d& p, int b, int s) {
    cloud_->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
    exact_.push_back(p);
    owner_.emplace_back(b, s);
  }
  Eigen::Vector3d at(int i) const { return exact_[static_cast<std::size_t>(i)]; }
  int nearest_fallback(const Eigen::Vector3d& q) const {
    int best = 0;
    for (std::size_t i = 1; i < exact_.size(); ++i)
      if ((exact_[i] - q).squaredNorm() < (exact_[best] - q).squaredNorm()) best = int(i);
    return best;
  }
  void test(const Eigen::Vector3d& q, int b, int s, Nearest& best) const {
    const auto& pts = c_.branches[b].points;
    if (pts.size() == 1) {
      if (s != 0) return;
      const double d = (q - pts[0].position_mm).norm();
      if (d < best.distance) best = {d, pts[0].radius_mm, b, 0, 0.0, pts[0].position_mm};
      return;
    }
    if (s < 0 || s + 1 >= static_cast<int>(pts.size())) return;
    const Eigen::Vector3d a = pts[s].position_mm, z = pts[s + 1].position_mm;
    const Eigen::Vector3d ab = z - a;
    const double l2 = ab.squaredNorm();
    const double t = l2 > 0.0 ? std::clamp((q - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
    const Eigen::Vector3d p = a + t * ab;
    const double d = (q - p).norm();
    if (d < best.distance)
      best = {d, pts[s].radius_mm + t * (pts[s + 1].radius_mm - pts[s].radius_mm), b, s, t, p};
  }

  const Centreline& c_;
  double h_;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud_;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree_;
  std::vector<Eigen::Vector3d> exact_;
  std::vector<std::pair<int, int>> owner_;
};

void accumulate(DistanceStats& s, double d) {
  ++s.count;
  s.mean_mm += d;
  s.rms_mm += d * d;
  s.max_mm = std::max(s.max_mm, d);
}
void finish(DistanceStats& s) {
  if (s.count == 0) {
    s.mean_mm = s.rms_mm = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  s.mean_mm /= double(s.count);
  s.rms_mm = std::sqrt(s.rms_mm / double(s.count));
}

// Node radius: the largest radius of the branch end points that touch it.
std::vector<double> node_radii(const Centreline& c) {
  std::vector<double> r(c.nodes.size(), 0.0);
  for (const CentrelineBranch& b : c.branches) {
    if (b.points.empty()) continue;
    if (b.start_node >= 0 && b.start_node < int(r.size())) r[b.start_node] = std::max(r[b.start_node], b.points.front().radius_mm);
    if (b.end_node >= 0 && b.end_node < int(r.size())) r[b.end_node] = std::max(r[b.end_node], b.points.back().radius_mm);
  }
  return r;
}

double branch_length(const CentrelineBranch& b) {
  double l = 0.0;
  for (std::size_t i = 1; i < b.points.size(); ++i) l += (b.points[i].position_mm - b.points[i - 1].position_mm).norm();
  return l;
}

// Path length from the source node to every node along the branches.
std::vector<double> distance_from_source(const Centreline& c) {
  const std::size_t n = c.nodes.size();
  std::vector<double> d(n, std::numeric_limits<double>::infinity());
  int src = c.source_node();
  if (src < 0 && !c.branches.empty()) src = c.branches[0].start_node;
  if (src < 0 || src >= int(n)) return d;
  std::vector<std::vector<std::pair<int, double>>> adj(n);
  for (const CentrelineBranch& b : c.branches) {
    if (b.start_node < 0 || b.end_node < 0 || b.start_node >= int(n) || b.end_node >= int(n)) continue;
    const double l = branch_length(b);
    adj[b.start_node].emplace_back(b.end_node, l);
    adj[b.end_node].emplace_back(b.start_node, l);
  }
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  d[src] = 0.0;
  q.emplace(0.0, src);
  while (!q.empty()) {
    const auto [dv, v] = q.top();
    q.pop();
    if (dv > d[v]) continue;
    for (const auto& [w, l] : adj[v])
      if (dv + l < d[w]) {
        d[w] = dv + l;
        q.emplace(d[w], w);
      }
  }
  return d;
}

}  // namespace

CentrelineMetrics compare_centrelines(const Centreline& ours, const Centreline& reference,
                                      const CentrelineMetricsOptions& options) {
  CentrelineMetrics m;
  const double step = options.sample_step_mm > 0.0 ? options.sample_step_mm : 0.1;
  const std::vector<Sample> a = resample_curve(ours, step);
  const std::vector<Sample> b = resample_curve(reference, step);
  const PolylineIndex index_ref(reference, step);
  const PolylineIndex index_ours(ours, step);

  const std::vector<double> ref_node_r = node_radii(reference);
  auto in_node_zone = [&](const Eigen::Vector3d& p) {
    if (!(options.node_exclusion_radii > 0.0)) return false;
    for (std::size_t k = 0; k < reference.nodes.size(); ++k)
      if ((p - reference.nodes[k].position_mm).norm() <= options.node_exclusion_radii * ref_node_r[k]) return true;
    return false;
  };
  // Our point beyond a reference Source/End: its nearest point is that end vertex and it lies
  // outward of the branch's end tangent.
  auto beyond_reference = [&](const Eigen::Vector3d& q, const Nearest& n) {
    if (n.branch < 0) return false;
    const CentrelineBranch& br = reference.branches[n.branch];
    const int last_seg = static_cast<int>(br.points.size()) - 2;
    int node = -1;
    Eigen::Vector3d outward;
    if (br.points.size() >= 2 && n.segment == 0 && n.t <= 0.0) {
      node = br.start_node;
      outward = br.points[0].position_mm - br.points[1].position_mm;
    } else if (br.points.size() >= 2 && n.segment == last_seg && n.t >= 1.0) {
      node = br.end_node;
      outward = br.points[last_seg + 1].position_mm - br.points[last_seg].position_mm;
    }
    if (node < 0 || node >= int(reference.nodes.size())) return false;
    if (reference.nodes[node].kind == NodeKind::Bifurcation) return false;
    return (q - n.point).dot(outward) > 0.0;
  };

  double rsum = 0.0, rbias = 0.0;
  for (const Sample& s : a) {
    const Nearest n = index_ref.query(s.p);
    if (n.branch < 0) break;
    if (options.clip_to_reference && beyond_reference(s.p, n)) continue;
    ++m.points_ours;
    accumulate(m.ours_to_reference, n.distance);
    if (n.distance <= n.radius) ++m.hits_ours;
    if (!in_node_zone(s.p)) {
      accumulate(m.ours_to_reference_core, n.distance);
      if (n.radius > 0.0) {
        const double e = (s.radius - n.radius) / n.radius;
        ++m.radius_points;
        rsum += std::abs(e);
        rbias += e;
        m.radius_error_max = std::max(m.radius_error_max, std::abs(e));
      }
    }
  }
  for (const Sample& s : b) {
    const Nearest n = index_ours.query(s.p);
    ++m.points_reference;
    if (n.branch < 0) {
      accumulate(m.reference_to_ours, std::numeric_limits<double>::infinity());
      continue;
    }
    accumulate(m.reference_to_ours, n.distance);
    if (n.distance <= s.radius) ++m.hits_reference;
    if (!in_node_zone(s.p)) accumulate(m.reference_to_ours_core, n.distance);
  }
  finish(m.ours_to_reference);
  finish(m.reference_to_ours);
  finish(m.ours_to_reference_core);
  finish(m.reference_to_ours_core);
  const std::size_t all = m.points_ours + m.points_reference;
  m.overlap = all > 0 ? double(m.hits_ours + m.hits_reference) / double(all) : 0.0;
  m.radius_error_mean = m.radius_points > 0 ? rsum / double(m.radius_points) : std::numeric_limits<double>::quiet_NaN();
  m.radius_bias = m.radius_points > 0 ? rbias / double(m.radius_points) : std::numeric_limits<double>::quiet_NaN();

  for (const CentrelineBranch& br : ours.branches) m.length_ours_mm += branch_length(br);
  for (const CentrelineBranch& br : reference.branches) m.length_reference_mm += branch_length(br);
  m.branches_ours = static_cast<int>(ours.branches.size());
  m.branches_reference = static_cast<int>(reference.branches.size());
  for (const CentrelineNode& n : ours.nodes) {
    m.bifurcations_ours += n.kind == NodeKind::Bifurcation;
    m.ends_ours += n.kind == NodeKind::End;
  }
  for (const CentrelineNode& n : reference.nodes) {
    m.bifurcations_reference += n.kind == NodeKind::Bifurcation;
    m.ends_reference += n.kind == NodeKind::End;
  }
  const std::vector<double> d_ours = distance_from_source(ours);
  const std::vector<double> d_ref = distance_from_source(reference);
  double esum = 0.0;
  for (std::size_t k = 0; k < reference.nodes.size(); ++k) {
    if (reference.nodes[k].kind != NodeKind::End || !std::isfinite(d_ref[k])) continue;
    int best = -1;
    for (std::size_t j = 0; j < ours.nodes.size(); ++j)
      if (ours.nodes[j].kind == NodeKind::End && std::isfinite(d_ours[j]) &&
          (best < 0 || (ours.nodes[j].position_mm - reference.nodes[k].position_mm).norm() <
                           (ours.nodes[best].position_mm - reference.nodes[k].position_mm).norm()))
        best = int(j);
    if (best < 0) continue;
    EndLength e;
    e.reference_mm = d_ref[k];
    e.ours_mm = d_ours[best];
    e.end_gap_mm = (ours.nodes[best].position_mm - reference.nodes[k].position_mm).norm();
    m.end_lengths.push_back(e);
    esum += std::abs(e.ours_mm - e.reference_mm);
    m.length_error_max_mm = std::max(m.length_error_max_mm, std::abs(e.ours_mm - e.reference_mm));
  }
  m.length_error_mean_mm = m.end_lengths.empty() ? std::numeric_limits<double>::quiet_NaN()
                                                 : esum / double(m.end_lengths.size());
  return m;
}

}  // namespace endoproto
