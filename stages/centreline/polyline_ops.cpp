#include "stages/centreline/polyline_ops.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace endoproto {

double polyline_length(const Polyline& p) {
  double l = 0.0;
  for (std::size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

std::vector<double> polyline_arcs(const Polyline& p) {
  std::vector<double> a(p.size(), 0.0);
  for (std::size_t i = 1; i < p.size(); ++i) a[i] = a[i - 1] + (p[i] - p[i - 1]).norm();
  return a;
}

Eigen::Vector3d point_at_arc(const Polyline& p, const std::vector<double>& arcs, double s) {
  if (p.empty()) return Eigen::Vector3d::Zero();
  if (s <= 0.0 || p.size() == 1) return p.front();
  if (s >= arcs.back()) return p.back();
  const auto it = std::upper_bound(arcs.begin(), arcs.end(), s);
  const std::size_t b = static_cast<std::size_t>(it - arcs.begin());
  const std::size_t a = b - 1;
  const double len = arcs[b] - arcs[a];
  const double t = len > 0.0 ? (s - arcs[a]) / len : 0.0;
  return p[a] + t * (p[b] - p[a]);
}

Polyline resample_uniform(const Polyline& p, double step_mm) {
  if (p.empty()) return {};
  const std::vector<double> arcs = polyline_arcs(p);
  const double length = arcs.back();
  if (!(length > 0.0)) return {p.front(), p.front()};
  const long n = std::max(1L, std::lround(length / step_mm));
  Polyline out;
  out.reserve(static_cast<std::size_t>(n + 1));
  for (long i = 0; i <= n; ++i) out.push_back(point_at_arc(p, arcs, length * double(i) / double(n)));
  out.back() = p.back();
  return out;
}

Polyline smooth_moving_average(const Polyline& p, int half_window) {
  const int n = static_cast<int>(p.size());
  if (n < 3 || half_window < 1) return p;
  Polyline out(p.size());
  for (int i = 0; i < n; ++i) {
    const int w = std::min({half_window, i, n - 1 - i});
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int k = -w; k <= w; ++k) sum += p[i + k];
    out[i] = sum / double(2 * w + 1);
  }
  return out;
}

std::vector<Eigen::Vector3d> polyline_tangents(const Polyline& p, int baseline) {
  const int n = static_cast<int>(p.size());
  std::vector<Eigen::Vector3d> t(p.size(), Eigen::Vector3d::UnitX());
  baseline = std::max(1, baseline);
  Eigen::Vector3d last = Eigen::Vector3d::UnitX();
  bool have_last = false;
  for (int i = 0; i < n; ++i) {
    const int a = std::max(0, i - baseline), b = std::min(n - 1, i + baseline);
    const Eigen::Vector3d d = p[b] - p[a];
    const double len = d.norm();
    if (len > 0.0) {
      last = d / len;
      have_last = true;
    }
    t[i] = last;
  }
  // Leading points with a degenerate neighbourhood take the first valid tangent.
  if (have_last) {
    int first = 0;
    while (first < n) {
      const int a = std::max(0, first - baseline), b = std::min(n - 1, first + baseline);
      if ((p[b] - p[a]).norm() > 0.0) break;
      ++first;
    }
    for (int i = 0; i < first && first < n; ++i) t[i] = t[first];
  }
  return t;
}

PolylineProjection project_on_polyline(const Polyline& p, const Eigen::Vector3d& q) {
  PolylineProjection best;
  best.distance_mm = INFINITY;
  if (p.empty()) return best;
  if (p.size() == 1) {
    best.point = p[0];
    best.distance_mm = (q - p[0]).norm();
    return best;
  }
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    const Eigen::Vector3d ab = p[i + 1] - p[i];
    const double l2 = ab.squaredNorm();
    double t = l2 > 0.0 ? (q - p[i]).dot(ab) / l2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    const Eigen::Vector3d c = p[i] + t * ab;
    const double d = (q - c).norm();
    if (d < best.distance_mm) {
      best.distance_mm = d;
      best.segment = static_cast<int>(i);
      best.t = t;
      best.point = c;
    }
  }
  return best;
}

Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& t) {
  const Eigen::Vector3d a = std::abs(t.x()) < 0.6 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return t.cross(a).normalized();
}

void append_hermite(Polyline& out, const Eigen::Vector3d& a, const Eigen::Vector3d& ta, const Eigen::Vector3d& b,
                    const Eigen::Vector3d& tb, double step) {
  const double chord = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::lround(chord / step)));
  for (int k = 1; k <= n; ++k) {
    const double u = double(k) / n, u2 = u * u, u3 = u2 * u;
    out.push_back((2 * u3 - 3 * u2 + 1) * a + (u3 - 2 * u2 + u) * chord * ta + (-2 * u3 + 3 * u2) * b +
                  (u3 - u2) * chord * tb);
  }
}

Eigen::Vector3d direction_at(const Polyline& l, int i, int dir, int span) {
  const int j = std::clamp(i + dir * span, 0, static_cast<int>(l.size()) - 1);
  const Eigen::Vector3d d = dir > 0 ? Eigen::Vector3d(l[j] - l[i]) : Eigen::Vector3d(l[i] - l[j]);
  return d.norm() > 0.0 ? Eigen::Vector3d(d.normalized()) : Eigen::Vector3d::Zero();
}

}  // namespace endoproto
