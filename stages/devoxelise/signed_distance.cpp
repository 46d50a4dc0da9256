#include "stages/devoxelise/signed_distance.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <stdexcept>

namespace endoproto {

namespace {

constexpr std::uint32_t kNone = 0xFFFFFFFFu;
// Lines gathered per block along the strided axes: 16 consecutive i (a cache line of slots);
// wider blocks were slower, their scratch no longer fitting the first-level caches.
constexpr int kLanes = 16;
constexpr double kInf = std::numeric_limits<double>::infinity();

inline std::uint32_t load_bits(const float* p) {
  std::uint32_t u;
  std::memcpy(&u, p, sizeof u);
  return u;
}
inline void store_bits(float* p, std::uint32_t u) { std::memcpy(p, &u, sizeof u); }

// Side 0 is the outside transform (it fills outside points from inside and band seeds), side 1
// the inside one (inside points from outside and band seeds). Every point that is not a band
// point is filled by exactly one side: side_of(c).
inline bool is_seed(std::uint8_t c, int side) {
  if (c & kGridExact) return true;
  return side == 0 ? (c & kGridInside) != 0 : (c & kGridInside) == 0;
}
inline int side_of(std::uint8_t c) { return (c & kGridInside) ? 1 : 0; }

// Lower envelope of the parabolas w2 (p - q)^2 + f[q] over the q with finite f (Felzenszwalb &
// Huttenlocher 2012); for every p the minimising q and the minimum. False when no f is finite.
struct Envelope {
  std::vector<std::int32_t> v;
  std::vector<double> z, g;
  void size(std::int64_t n) {
    v.resize(static_cast<size_t>(n));
    z.resize(static_cast<size_t>(n) + 1);
    g.resize(static_cast<size_t>(n));
  }
  bool run(const double* f, std::int64_t n, double w2, std::int32_t* arg, double* value) {
    std::int32_t* V = v.data();
    double* Z = z.data();
    double* G = g.data();
    std::int64_t k = -1;
    for (std::int64_t q = 0; q < n; ++q) {
      if (!(f[q] < kInf)) continue;
      const double dq = static_cast<double>(q);
      const double gq = f[q] + w2 * dq * dq;
      double s = -kInf;
      while (k >= 0) {
        // z[0] = -inf stops the scan back at k = 0.
        s = (gq - G[k]) / (2.0 * w2 * (dq - V[k]));
        if (s > Z[k]) break;
        --k;
      }
      ++k;
      V[k] = static_cast<std::int32_t>(q);
      G[k] = gq;
      Z[k] = k == 0 ? -kInf : s;
    }
    if (k < 0) return false;
    Z[k + 1] = kInf;
    std::int64_t j = 0;
    for (std::int64_t p = 0; p < n; ++p) {
      const double dp = static_cast<double>(p);
      while (Z[j + 1] < dp) ++j;
      const double d = dp - V[j];
      arg[p] = V[j];
      value[p] = w2 * d * d + (G[j] - w2 * static_cast<double>(V[j]) * V[j]);
    }
    return true;
  }
};

struct Kernel {
  std::int64_t nx, ny, nz, nxy;
  double h[3];
  const std::uint8_t* cls;
  float* dist;
  const BandPoints* band;
  Eigen::Vector3d origin;
  Eigen::Matrix3d A;  // world from index

  // Pass 1, along i: the nearest seed of a row is the previous or the next one, found by two
  // sweeps. Slots of the row's non-band points get the seed's i (or kNone).
  void row(std::int64_t base, std::vector<std::int32_t>& last0, std::vector<std::int32_t>& last1) const {
    const std::uint8_t* c = cls + base;
    float* d = dist + base;
    const std::int64_t n = nx;
    std::int32_t l0 = -1, l1 = -1;
    bool any_need = false;
    for (std::int64_t p = 0; p < n; ++p) {
      const std::uint8_t cp = c[p];
      if (is_seed(cp, 0)) l0 = static_cast<std::int32_t>(p);
      if (is_seed(cp, 1)) l1 = static_cast<std::int32_t>(p);
      last0[static_cast<size_t>(p)] = l0;
      last1[static_cast<size_t>(p)] = l1;
      any_need = any_need || !(cp & kGridExact);
    }
    if (!any_need) return;
    std::int32_t r0 = -1, r1 = -1;
    for (std::int64_t p = n - 1; p >= 0; --p) {
      const std::uint8_t cp = c[p];
      if (is_seed(cp, 0)) r0 = static_cast<std::int32_t>(p);
      if (is_seed(cp, 1)) r1 = static_cast<std::int32_t>(p);
      if (cp & kGridExact) continue;
      const int side = side_of(cp);
      const std::int32_t l = side ? last1[static_cast<size_t>(p)] : last0[static_cast<size_t>(p)];
      const std::int32_t r = side ? r1 : r0;
      std::int32_t best = l;
      if (r >= 0 && (l < 0 || r - p < p - l)) best = r;
      store_bits(d + p, best < 0 ? kNone : static_cast<std::uint32_t>(best));
    }
  }

  struct Lanes {
    std::vector<std::uint8_t> c;     // [lane][n]
    std::vector<std::uint32_t> in;   // [lane][n], slot contents before the pass
    std::vector<std::uint32_t> out;  // [lane][n], slot contents after it
    std::vector<double> f, value;
    std::vector<std::int32_t> arg;
    std::vector<std::uint32_t> seed_band;  // pass 3: band index of the seed, or kNone
    Envelope env;
    DistanceStats stats{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(), 0};
    void size(std::int64_t n) {
      c.resize(static_cast<size_t>(n * kLanes));
      in.resize(static_cast<size_t>(n * kLanes));
      out.resize(static_cast<size_t>(n * kLanes));
      f.resize(static_cast<size_t>(n));
      value.resize(static_cast<size_t>(n));
      arg.resize(static_cast<size_t>(n));
      seed_band.resize(static_cast<size_t>(n));
      env.size(n);
    }
  };

  // Passes 2 (axis 1, along j) and 3 (axis 2, along k) over `lanes` lines starting at base,
  // base + 1, ...: lane l runs through (i0 + l, j0) for axis 2, (i0 + l, k) for axis 1. After
  // pass 2 a slot holds the seed's i | j << 16; pass 3 writes the final distance.
  void columns(int axis, std::int64_t base, int lanes, std::int64_t i0, std::int64_t j0, Lanes& s) const {
    const std::int64_t n = axis == 1 ? ny : nz;
    const std::int64_t stride = axis == 1 ? nx : nxy;
    const double w2 = h[axis] * h[axis];
    int need[kLanes][2] = {};
    for (std::int64_t p = 0; p < n; ++p) {
      const std::uint8_t* cp = cls + base + p * stride;
      const float* dp = dist + base + p * stride;
      for (int l = 0; l < lanes; ++l) {
        const std::uint8_t c = cp[l];
        s.c[static_cast<size_t>(l * n + p)] = c;
        s.in[static_cast<size_t>(l * n + p)] = load_bits(dp + l);
        if (!(c & kGridExact)) ++need[l][side_of(c)];
      }
    }
    bool wrote = false;
    for (int l = 0; l < lanes; ++l) {
      const std::uint8_t* c = s.c.data() + l * n;
      const std::uint32_t* in = s.in.data() + l * n;
      std::uint32_t* out = s.out.data() + l * n;
      const std::int64_t qi = i0 + l;
      for (int side = 0; side < 2; ++side) {
        if (need[l][side] == 0) continue;
        wrote = true;
        for (std::int64_t p = 0; p < n; ++p) {
          double fp;
          if (is_seed(c[p], side)) {
            fp = 0.0;
          } else if (in[p] == kNone) {
            fp = kInf;
          } else if (axis == 1) {
            const double dx = (static_cast<double>(in[p]) - static_cast<double>(qi)) * h[0];
            fp = dx * dx;
          } else {
            const double dx = (static_cast<double>(in[p] & 0xFFFFu) - static_cast<double>(qi)) * h[0];
            const double dy = (static_cast<double>(in[p] >> 16) - static_cast<double>(j0)) * h[1];
            fp = dx * dx + dy * dy;
          }
          s.f[static_cast<size_t>(p)] = fp;
        }
        const bool found = s.env.run(s.f.data(), n, w2, s.arg.data(), s.value.data());
        for (std::int64_t p = 0; p < n; ++p) {
          if ((c[p] & kGridExact) || side_of(c[p]) != side) continue;
          if (!found) {
            if (axis == 1) {
              out[p] = kNone;
            } else {
              const float inf = side == 0 ? std::numeric_limits<float>::infinity() : -std::numeric_limits<float>::infinity();
              std::memcpy(&out[p], &inf, sizeof inf);
              s.seed_band[static_cast<size_t>(p)] = kNone;
            }
            continue;
          }
          const std::int64_t q = s.arg[static_cast<size_t>(p)];
          const bool q_seed = is_seed(c[q], side);
          if (axis == 1) {
            const std::uint32_t fi = q_seed ? static_cast<std::uint32_t>(qi) : in[q];
            out[p] = fi | (static_cast<std::uint32_t>(q) << 16);
            continue;
          }
          const std::uint32_t fi = q_seed ? static_cast<std::uint32_t>(qi) : (in[q] & 0xFFFFu);
          const std::uint32_t fj = q_seed ? static_cast<std::uint32_t>(j0) : (in[q] >> 16);
          const std::int64_t seed = static_cast<std::int64_t>(fi) + nx * static_cast<std::int64_t>(fj) + nxy * q;
          double d = std::sqrt(s.value[static_cast<size_t>(p)]);
          std::uint32_t b = kNone;
          if (cls[seed] & kGridExact) {
            // Band seeds hold their index into the band points until the very end: the bound
            // through the seed, |p - q| + |d(q)|.
            b = load_bits(dist + seed);
            d += std::abs(static_cast<double>(band->distance_mm[b]));
          }
          s.seed_band[static_cast<size_t>(p)] = b;
          const float v = static_cast<float>(side == 0 ? d : -d);
          std::memcpy(&out[p], &v, sizeof v);
        }
        if (axis == 2 && found) refine(n, qi, j0, side, c, out, s);
      }
    }
    if (!wrote) return;
    for (std::int64_t p = 0; p < n; ++p) {
      float* dp = dist + base + p * stride;
      for (int l = 0; l < lanes; ++l)
        if (!(s.c[static_cast<size_t>(l * n + p)] & kGridExact)) store_bits(dp + l, s.out[static_cast<size_t>(l * n + p)]);
    }
    if (axis != 2) return;
    for (int l = 0; l < lanes; ++l)
      for (std::int64_t p = 0; p < n; ++p) {
        if (s.c[static_cast<size_t>(l * n + p)] & kGridExact) continue;
        float v;
        std::memcpy(&v, &s.out[static_cast<size_t>(l * n + p)], sizeof v);
        if (!std::isfinite(v)) {
          ++s.stats.unseeded;
          continue;
        }
        s.stats.min_mm = std::min(s.stats.min_mm, static_cast<double>(v));
        s.stats.max_mm = std::max(s.stats.max_mm, static_cast<double>(v));
      }
  }

  // The value of a final point is the smaller of two upper bounds of its distance: |p - q| +
  // |d(q)| through its seed q (above), and |p - c(b)| to the closest surface points of the band
  // seeds of itself and its two line neighbours (on curved walls the nearest lattice seed may
  // sit beside p's normal; its neighbours' seeds are a cheap remedy).
  void refine(std::int64_t n, std::int64_t qi, std::int64_t qj, int side, const std::uint8_t* c, std::uint32_t* out,
              Lanes& s) const {
    const Eigen::Vector3d x0 = origin + A * Eigen::Vector3d(static_cast<double>(qi), static_cast<double>(qj), 0.0);
    const Eigen::Vector3d step = A.col(2);
    for (std::int64_t p = 0; p < n; ++p) {
      if ((c[p] & kGridExact) || side_of(c[p]) != side) continue;
      float v;
      std::memcpy(&v, &out[p], sizeof v);
      double best = std::abs(static_cast<double>(v));
      const Eigen::Vector3d x = x0 + static_cast<double>(p) * step;
      const std::uint32_t own = s.seed_band[static_cast<size_t>(p)];
      if (own != kNone) best = std::min(best, (x - band->closest_mm[own].cast<double>()).norm());
      for (const std::int64_t r : {p - 1, p + 1}) {
        if (r < 0 || r >= n || (c[r] & kGridExact) || side_of(c[r]) != side) continue;
        const std::uint32_t b = s.seed_band[static_cast<size_t>(r)];
        if (b != kNone && b != own) best = std::min(best, (x - band->closest_mm[b].cast<double>()).norm());
      }
      v = static_cast<float>(side == 0 ? best : -best);
      std::memcpy(&out[p], &v, sizeof v);
    }
  }
};

}  // namespace

DistanceStats propagate_signed_distance(const ImageGeometry& grid, const std::vector<std::uint8_t>& cls,
                                        const BandPoints& band, std::vector<float>& distance, int threads,
                                        const ProgressFn& progress) {
  threads = resolve_threads(threads);
  Kernel K;
  K.nx = grid.size[0];
  K.ny = grid.size[1];
  K.nz = grid.size[2];
  K.nxy = K.nx * K.ny;
  for (int a = 0; a < 3; ++a) K.h[a] = grid.spacing_mm[a];
  const std::int64_t count = K.nxy * K.nz;
  if (static_cast<std::int64_t>(cls.size()) != count)
    throw std::invalid_argument("propagate_signed_distance: classes do not match the grid");
  if (band.distance_mm.size() != band.index.size() || band.closest_mm.size() != band.index.size())
    throw std::invalid_argument("propagate_signed_distance: inconsistent band points");
  if (K.nx > 65535 || K.ny > 65535 || count > 4294967295LL)
    throw std::length_error("propagate_signed_distance: grid axes above 65535 points");
  distance.resize(static_cast<size_t>(count));
  K.cls = cls.data();
  K.dist = distance.data();
  K.band = &band;
  K.origin = grid.origin_mm;
  K.A = grid.world_from_index_linear();
  const auto nb = static_cast<std::int64_t>(band.index.size());
  for (std::int64_t b = 0; b < nb; ++b) {
    const std::int64_t n = band.index[static_cast<size_t>(b)];
    if (n < 0 || n >= count || !(cls[static_cast<size_t>(n)] & kGridExact))
      throw std::invalid_argument("propagate_signed_distance: band point not marked exact");
    store_bits(distance.data() + n, static_cast<std::uint32_t>(b));
  }
  auto report = [&](double f) {
    if (progress) progress("distance", f);
  };

  parallel_for(K.ny * K.nz, 256, threads, [&](std::int64_t b, std::int64_t e) {
    std::vector<std::int32_t> l0(static_cast<size_t>(K.nx)), l1(static_cast<size_t>(K.nx));
    for (std::int64_t r = b; r < e; ++r) K.row(r * K.nx, l0, l1);
  }, [&](double f) { report(0.1 * f); });

  const std::int64_t iblocks = (K.nx + kLanes - 1) / kLanes;
  parallel_for(K.nz * iblocks, 16, threads, [&](std::int64_t b, std::int64_t e) {
    Kernel::Lanes s;
    s.size(K.ny);
    for (std::int64_t g = b; g < e; ++g) {
      const std::int64_t k = g / iblocks, i0 = (g % iblocks) * kLanes;
      const int lanes = static_cast<int>(std::min<std::int64_t>(kLanes, K.nx - i0));
      K.columns(1, i0 + K.nxy * k, lanes, i0, 0, s);
    }
  }, [&](double f) { report(0.1 + 0.4 * f); });

  std::mutex stats_mutex;
  DistanceStats stats{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(), 0};
  parallel_for(K.ny * iblocks, 16, threads, [&](std::int64_t b, std::int64_t e) {
    Kernel::Lanes s;
    s.size(K.nz);
    for (std::int64_t g = b; g < e; ++g) {
      const std::int64_t j = g / iblocks, i0 = (g % iblocks) * kLanes;
      const int lanes = static_cast<int>(std::min<std::int64_t>(kLanes, K.nx - i0));
      K.columns(2, i0 + K.nx * j, lanes, i0, j, s);
    }
    // Minimum, maximum and counts do not depend on the order of merging.
    std::lock_guard<std::mutex> lock(stats_mutex);
    stats.min_mm = std::min(stats.min_mm, s.stats.min_mm);
    stats.max_mm = std::max(stats.max_mm, s.stats.max_mm);
    stats.unseeded += s.stats.unseeded;
  }, [&](double f) { report(0.5 + 0.5 * f); });

  for (std::int64_t b = 0; b < nb; ++b) {
    const float v = band.distance_mm[static_cast<size_t>(b)];
    distance[static_cast<size_t>(band.index[static_cast<size_t>(b)])] = v;
    stats.min_mm = std::min(stats.min_mm, static_cast<double>(v));
    stats.max_mm = std::max(stats.max_mm, static_cast<double>(v));
  }
  if (!(stats.min_mm <= stats.max_mm)) stats.min_mm = stats.max_mm = 0.0;
  return stats;
}

std::vector<float> signed_edt(const std::vector<std::uint8_t>& inside, const ImageGeometry& grid, int threads) {
  std::vector<std::uint8_t> cls(inside.size());
  for (size_t n = 0; n < inside.size(); ++n) cls[n] = inside[n] ? kGridInside : 0;
  std::vector<float> d;
  propagate_signed_distance(grid, cls, BandPoints{}, d, threads);
  return d;
}

ImageGeometry distance_grid_geometry(const ImageGeometry& scan, std::optional<double> spacing_mm) {
  ImageGeometry g;
  g.direction = scan.direction;
  // Index -1 of the scan along every axis: the padding layer.
  g.origin_mm = scan.origin_mm - scan.direction * scan.spacing_mm;
  for (int a = 0; a < 3; ++a) {
    const std::int64_t n = scan.size[static_cast<size_t>(a)];
    if (!spacing_mm) {
      g.spacing_mm[a] = scan.spacing_mm[a];
      g.size[static_cast<size_t>(a)] = n + 2;
    } else {
      const double extent = static_cast<double>(n + 1) * scan.spacing_mm[a];
      g.spacing_mm[a] = *spacing_mm;
      g.size[static_cast<size_t>(a)] = static_cast<std::int64_t>(std::ceil(extent / *spacing_mm - 1e-9)) + 1;
    }
  }
  return g;
}

}  // namespace endoproto
