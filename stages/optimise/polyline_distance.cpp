#include "stages/optimise/polyline_distance.hpp"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

namespace endoproto {

namespace {

struct Segment {
  Eigen::Vector3d a, d;  // from a to a + d
  double inv_length2;    // 0 for a degenerate segment
};

inline double squared_distance(const Segment& s, const Eigen::Vector3d& p) {
  const Eigen::Vector3d ap = p - s.a;
  const double t = std::clamp(ap.dot(s.d) * s.inv_length2, 0.0, 1.0);
  return (ap - t * s.d).squaredNorm();
}

// Above this a grid's cell grows: each grid stays under ~40 MB whatever the polyline's extent.
constexpr std::int64_t kMaxCells = std::int64_t{4} << 20;

// Cells of one size holding, for the cells within `band` of the polyline, the segments that can
// be nearest to a point of the cell (see the header).
class CandidateGrid {
 public:
  CandidateGrid(const std::vector<Segment>& segments, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                double cell, double band) {
    const double margin = band + 2.0 * cell;
    const Eigen::Vector3d extent = (hi - lo).array() + 2.0 * margin;
    cell_ = cell;
    const double volume = extent.x() * extent.y() * extent.z();
    if (volume / (cell_ * cell_ * cell_) > double(kMaxCells)) cell_ = std::cbrt(volume / double(kMaxCells)) * 1.01;
    origin_ = lo.array() - margin;
    inverse_cell_ = 1.0 / cell_;
    n_[0] = static_cast<std::int64_t>(std::ceil(extent.x() / cell_)) + 1;
    n_[1] = static_cast<std::int64_t>(std::ceil(extent.y() / cell_)) + 1;
    n_[2] = static_cast<std::int64_t>(std::ceil(extent.z() / cell_)) + 1;
    const std::int64_t cells = n_[0] * n_[1] * n_[2];

    const double diagonal = std::sqrt(3.0) * cell_;
    const double reach = band + diagonal;
    std::vector<double> dmin(static_cast<std::size_t>(cells), std::numeric_limits<double>::infinity());
    for (const Segment& s : segments)
      for_cells_near(s, reach, [&](std::int64_t c, const Eigen::Vector3d& x) {
        double& d = dmin[static_cast<std::size_t>(c)];
        d = std::min(d, squared_distance(s, x));
      });
    for (double& d : dmin) d = std::sqrt(d);

    // Rounding margin: a candidate too many costs a few nanoseconds, one too few a wrong answer.
    const auto keeps = [&](std::int64_t c, double d2) {
      const double dc = dmin[static_cast<std::size_t>(c)];
      if (!(dc <= band)) return false;
      const double r = dc + diagonal + 1e-9 * (1.0 + dc);
      return d2 <= r * r;
    };
    offsets_.assign(static_cast<std::size_t>(cells) + 1, 0);
    for (const Segment& s : segments)
      for_cells_near(s, reach, [&](std::int64_t c, const Eigen::Vector3d& x) {
        if (keeps(c, squared_distance(s, x))) ++offsets_[static_cast<std::size_t>(c) + 1];
      });
    for (std::size_t c = 1; c < offsets_.size(); ++c) offsets_[c] += offsets_[c - 1];
    candidates_.resize(offsets_.back());
    std::vector<std::uint32_t> fill(offsets_.begin(), offsets_.end() - 1);
    for (const Segment& s : segments)
      for_cells_near(s, reach, [&](std::int64_t c, const Eigen::Vector3d& x) {
        if (keeps(c, squared_distance(s, x))) candidates_[fill[static_cast<std::size_t>(c)]++] = s;
      });
  }

  double cell() const { return cell_; }

  // Squared distance, or -1 when p's cell holds no list (outside the band or the grid).
  double squared_distance_or_none(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d g = (p - origin_) * inverse_cell_;
    if (!(g.x() >= 0.0 && g.y() >= 0.0 && g.z() >= 0.0 && g.x() < double(n_[0]) && g.y() < double(n_[1]) &&
          g.z() < double(n_[2])))
      return -1.0;
    const std::size_t c = static_cast<std::size_t>(
        index(static_cast<std::int64_t>(g.x()), static_cast<std::int64_t>(g.y()), static_cast<std::int64_t>(g.z())));
    const std::uint32_t b = offsets_[c], e = offsets_[c + 1];
    if (b == e) return -1.0;
    double best = std::numeric_limits<double>::infinity();
    for (std::uint32_t i = b; i < e; ++i) best = std::min(best, squared_distance(candidates_[i], p));
    return best;
  }

 private:
  std::int64_t index(std::int64_t i, std::int64_t j, std::int64_t k) const { return (k * n_[1] + j) * n_[0] + i; }

  // Calls f(cell index, centre) for every cell whose centre may lie within r of segment s.
  template <class F>
  void for_cells_near(const Segment& s, double r, F&& f) const {
    const Eigen::Vector3d lo = s.a.cwiseMin(s.a + s.d).array() - r, hi = s.a.cwiseMax(s.a + s.d).array() + r;
    std::int64_t i0[3], i1[3];
    for (int a = 0; a < 3; ++a) {
      i0[a] = std::max<std::int64_t>(0, static_cast<std::int64_t>(std::floor((lo[a] - origin_[a]) / cell_ - 0.5)));
      i1[a] = std::min<std::int64_t>(n_[a] - 1, static_cast<std::int64_t>(std::ceil((hi[a] - origin_[a]) / cell_ - 0.5)));
    }
    for (std::int64_t k = i0[2]; k <= i1[2]; ++k)
      for (std::int64_t j = i0[1]; j <= i1[1]; ++j)
        for (std::int64_t i = i0[0]; i <= i1[0]; ++i)
          f(index(i, j, k), origin_ + cell_ * Eigen::Vector3d(double(i) + 0.5, double(j) + 0.5, double(k) + 0.5));
  }

  Eigen::Vector3d origin_;
  double cell_ = 1.0, inverse_cell_ = 1.0;
  std::int64_t n_[3] = {0, 0, 0};
  std::vector<std::uint32_t> offsets_;  // cells + 1 entries into candidates_
  // Copies of the segments, cell after cell: a query reads one contiguous run.
  std::vector<Segment> candidates_;
};

}  // namespace

struct PolylineDistance::Impl {
  std::vector<Segment> segments;
  std::vector<CandidateGrid> grids;  // fine first
  // Beyond the grids' bands.
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
  std::vector<std::uint32_t> sample_segment;
  double sample_step = 1.0;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;

  double far_distance(const Eigen::Vector3d& p) const {
    const pcl::PointXYZ q(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    if (tree.nearestKSearch(q, 1, idx, d2) < 1) return brute(p);
    // Samples carry float rounding (~1e-5 mm at 200 mm): the margin keeps the candidate set whole.
    const double radius = std::sqrt(double(d2[0])) + 0.5 * sample_step + 1e-3;
    idx.clear();
    d2.clear();
    tree.radiusSearch(q, radius, idx, d2);
    double best = std::numeric_limits<double>::infinity();
    for (int i : idx) best = std::min(best, squared_distance(segments[sample_segment[static_cast<std::size_t>(i)]], p));
    return std::isfinite(best) ? std::sqrt(best) : brute(p);
  }

  double brute(const Eigen::Vector3d& p) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Segment& s : segments) best = std::min(best, squared_distance(s, p));
    return std::sqrt(best);
  }
};

PolylineDistance::PolylineDistance(const std::vector<Eigen::Vector3d>& points, double cell_mm, double band_mm)
    : impl_(std::make_unique<Impl>()) {
  if (points.empty()) throw std::invalid_argument("PolylineDistance: no point");
  if (!(cell_mm > 0.0) || !(band_mm >= 0.0)) throw std::invalid_argument("PolylineDistance: bad cell or band");
  Impl& m = *impl_;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    const Eigen::Vector3d d = points[i + 1] - points[i];
    const double l2 = d.squaredNorm();
    if (l2 > 0.0) m.segments.push_back({points[i], d, 1.0 / l2});
  }
  if (m.segments.empty()) m.segments.push_back({points.front(), Eigen::Vector3d::Zero(), 0.0});

  Eigen::Vector3d lo = points.front(), hi = points.front();
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  // Coarser grids (cells and bands 4 and 16 times larger) catch the gaps of chains that leave
  // the fine band, common in early generations; the kd-tree handles the rest.
  for (double scale : {1.0, 4.0, 16.0}) m.grids.emplace_back(m.segments, lo, hi, scale * cell_mm, scale * band_mm);

  m.sample_step = m.grids.front().cell();
  for (std::size_t si = 0; si < m.segments.size(); ++si) {
    const Segment& s = m.segments[si];
    const int n = std::max(1, static_cast<int>(std::ceil(std::sqrt(s.d.squaredNorm()) / m.sample_step)));
    for (int k = 0; k <= n; ++k) {
      const Eigen::Vector3d p = s.a + (double(k) / n) * s.d;
      m.cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
      m.sample_segment.push_back(static_cast<std::uint32_t>(si));
    }
  }
  m.tree.setInputCloud(m.cloud);
}

PolylineDistance::~PolylineDistance() = default;
PolylineDistance::PolylineDistance(PolylineDistance&&) noexcept = default;
PolylineDistance& PolylineDistance::operator=(PolylineDistance&&) noexcept = default;

double PolylineDistance::distance(const Eigen::Vector3d& p) const {
  const Impl& m = *impl_;
  if (!p.allFinite()) return std::numeric_limits<double>::quiet_NaN();
  for (const CandidateGrid& g : m.grids) {
    const double d2 = g.squared_distance_or_none(p);
    if (d2 >= 0.0) return std::sqrt(d2);
  }
  return m.far_distance(p);
}

double PolylineDistance::distance_brute_force(const Eigen::Vector3d& p) const { return impl_->brute(p); }

double PolylineDistance::cell_mm() const { return impl_->grids.front().cell(); }

}  // namespace endoproto
