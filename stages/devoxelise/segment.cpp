#include "stages/devoxelise/segment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "formats/error.hpp"
#include "stages/devoxelise/parallel.hpp"

namespace endoproto {

Volume PaddedMask::to_volume(const ImageGeometry& scan) const {
  Volume v = make_volume(scan, PixelType::UInt8);
  auto& out = v.as<std::uint8_t>();
  const std::int64_t nx = scan.size[0], ny = scan.size[1], nz = scan.size[2];
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j) {
      const std::uint8_t* src = inside.data() + index(1, j + 1, k + 1);
      std::copy(src, src + nx, out.data() + scan.linear_index(0, j, k));
    }
  return v;
}

void to_signed_field(std::vector<float>& values, double iso, InsideSide inside, int threads) {
  const float t = static_cast<float>(iso);
  const bool above = inside == InsideSide::Above;
  float* data = values.data();
  parallel_for(static_cast<std::int64_t>(values.size()), 1 << 20, threads,
               [&](std::int64_t b, std::int64_t e) {
                 if (above)
                   for (std::int64_t n = b; n < e; ++n) data[n] = t - data[n];
                 else
                   for (std::int64_t n = b; n < e; ++n) data[n] = data[n] - t;
               });
}

namespace {

std::vector<float> gaussian_kernel(double sigma_voxels, int& radius) {
  radius = std::max(1, static_cast<int>(std::ceil(3.0 * sigma_voxels)));
  std::vector<float> w(static_cast<size_t>(2 * radius + 1));
  double sum = 0.0;
  for (int r = -radius; r <= radius; ++r) {
    const double x = r / sigma_voxels;
    const double v = std::exp(-0.5 * x * x);
    w[static_cast<size_t>(r + radius)] = static_cast<float>(v);
    sum += v;
  }
  for (auto& x : w) x = static_cast<float>(x / sum);
  return w;
}

// Convolves `lanes` interleaved lines of length n (buffer laid out [n + 2 radius][lanes], border
// already replicated) into out[n][lanes].
void convolve_lanes(const float* in, float* out, std::int64_t n, int lanes, const std::vector<float>& w,
                    int radius) {
  for (std::int64_t p = 0; p < n; ++p) {
    float* o = out + p * lanes;
    for (int l = 0; l < lanes; ++l) o[l] = 0.0f;
    for (int r = 0; r <= 2 * radius; ++r) {
      const float wr = w[static_cast<size_t>(r)];
      const float* s = in + (p + r) * lanes;
      for (int l = 0; l < lanes; ++l) o[l] += wr * s[l];
    }
  }
}

// One axis of the separable filter. Lines along `axis` are gathered in blocks of consecutive i
// (lanes), so strided axes are read a cache line at a time.
void smooth_axis(std::vector<float>& values, const std::array<std::int64_t, 3>& size, int axis,
                 double sigma_voxels, int threads) {
  const std::int64_t n = size[static_cast<size_t>(axis)];
  if (n < 2) return;
  int radius = 0;
  const std::vector<float> w = gaussian_kernel(sigma_voxels, radius);
  const std::int64_t nx = size[0], ny = size[1], nz = size[2];
  const int lanes_max = axis == 0 ? 1 : 16;
  // Line start offsets: for axis 0 lines are rows (j, k); for axis 1 (i-block, k); for axis 2
  // (i-block, j). `outer` enumerates the independent line groups.
  const std::int64_t iblocks = axis == 0 ? 1 : (nx + lanes_max - 1) / lanes_max;
  const std::int64_t outer = axis == 0 ? ny * nz : (axis == 1 ? nz : ny) * iblocks;
  const std::int64_t stride = axis == 0 ? 1 : (axis == 1 ? nx : nx * ny);
  float* data = values.data();
  parallel_for(outer, std::max<std::int64_t>(1, outer / (threads * 16 + 1)), threads,
               [&](std::int64_t b, std::int64_t e) {
                 std::vector<float> in(static_cast<size_t>((n + 2 * radius) * lanes_max));
                 std::vector<float> out(static_cast<size_t>(n * lanes_max));
                 for (std::int64_t g = b; g < e; ++g) {
                   std::int64_t base, lanes;
                   if (axis == 0) {
                     base = g * nx;
                     lanes = 1;
                   } else {
                     const std::int64_t line = g / iblocks, ib = g % iblocks;
                     const std::int64_t i0 = ib * lanes_max;
                     lanes = std::min<std::int64_t>(lanes_max, nx - i0);
                     base = axis == 1 ? i0 + nx * ny * line : i0 + nx * line;
                   }
                   const int L = static_cast<int>(lanes);
                   for (std::int64_t q = -radius; q < n + radius; ++q) {
                     const std::int64_t c = std::clamp<std::int64_t>(q, 0, n - 1);
                     const float* src = data + base + c * stride;
                     float* dst = in.data() + (q + radius) * L;
                     for (int l = 0; l < L; ++l) dst[l] = src[l];
                   }
                   convolve_lanes(in.data(), out.data(), n, L, w, radius);
                   for (std::int64_t p = 0; p < n; ++p) {
                     float* dst = data + base + p * stride;
                     const float* src = out.data() + p * L;
                     for (int l = 0; l < L; ++l) dst[l] = src[l];
                   }
                 }
               });
}

struct Seed {
  std::int32_t x, y, z;
};

struct Box {
  std::int64_t lo[3], hi[3];  // inclusive
};

// Scanline flood fill over voxels for which match(v) holds, writing `value` (match(value) must be
// false). Runs along i are filled whole; the neighbouring rows are scanned over the run (6-
// connectivity: rows j +- 1, k +- 1 over the same span) or over the run widened by one (26-
// connectivity: the 8 surrounding rows). The stack holds one entry per run found, so a fill of
// the whole grid needs memory proportional to its rows, not its voxels. Returns the count.
template <class Match>
std::int64_t scanline_fill(std::vector<std::uint8_t>& m, const std::array<std::int64_t, 3>& P, Seed start,
                           const Match& match, std::uint8_t value, bool conn26, const Box& box,
                           Box* filled_bounds) {
  std::int64_t count = 0;
  std::vector<Seed> stack;
  stack.push_back(start);
  const std::int64_t nx = P[0], nxy = P[0] * P[1];
  while (!stack.empty()) {
    const Seed s = stack.back();
    stack.pop_back();
    std::uint8_t* row = m.data() + nx * s.y + nxy * s.z;
    if (!match(row[s.x])) continue;
    std::int64_t xl = s.x, xr = s.x;
    while (xl - 1 >= box.lo[0] && match(row[xl - 1])) --xl;
    while (xr + 1 <= box.hi[0] && match(row[xr + 1])) ++xr;
    std::fill(row + xl, row + xr + 1, value);
    count += xr - xl + 1;
    if (filled_bounds) {
      Box& fb = *filled_bounds;
      fb.lo[0] = std::min(fb.lo[0], xl);
      fb.hi[0] = std::max(fb.hi[0], xr);
      fb.lo[1] = std::min<std::int64_t>(fb.lo[1], s.y);
      fb.hi[1] = std::max<std::int64_t>(fb.hi[1], s.y);
      fb.lo[2] = std::min<std::int64_t>(fb.lo[2], s.z);
      fb.hi[2] = std::max<std::int64_t>(fb.hi[2], s.z);
    }
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy) {
        if (dy == 0 && dz == 0) continue;
        if (!conn26 && dy != 0 && dz != 0) continue;
        const std::int64_t y = s.y + dy, z = s.z + dz;
        if (y < box.lo[1] || y > box.hi[1] || z < box.lo[2] || z > box.hi[2]) continue;
        const std::uint8_t* nrow = m.data() + nx * y + nxy * z;
        const std::int64_t x0 = conn26 ? std::max(xl - 1, box.lo[0]) : xl;
        const std::int64_t x1 = conn26 ? std::min(xr + 1, box.hi[0]) : xr;
        bool in_run = false;
        for (std::int64_t x = x0; x <= x1; ++x) {
          const bool mt = match(nrow[x]);
          if (mt && !in_run)
            stack.push_back({static_cast<std::int32_t>(x), static_cast<std::int32_t>(y),
                             static_cast<std::int32_t>(z)});
          in_run = mt;
        }
      }
  }
  return count;
}

std::string format_point(const Eigen::Vector3d& p) {
  std::ostringstream s;
  s.precision(6);
  s << "(" << p.x() << ", " << p.y() << ", " << p.z() << ") mm";
  return s.str();
}

// Mask states while segmenting.
constexpr std::uint8_t kBackground = 0, kCandidate = 1, kOther = 2, kKept = 3, kExterior = 4;

}  // namespace

void gaussian_smooth(std::vector<float>& values, const ImageGeometry& geometry, double sigma_mm,
                     int threads) {
  if (!(sigma_mm > 0.0)) return;
  for (int a = 0; a < 3; ++a)
    smooth_axis(values, geometry.size, a, sigma_mm / geometry.spacing_mm[a], threads);
}

double otsu_threshold(const std::vector<float>& values, int bins) {
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (float v : values) {
    if (std::isnan(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (!(hi > lo)) return lo;
  bins = std::max(2, bins);
  std::vector<double> hist(static_cast<size_t>(bins), 0.0);
  const double scale = bins / (static_cast<double>(hi) - lo);
  for (float v : values) {
    if (std::isnan(v)) continue;
    const int b = std::min(bins - 1, static_cast<int>((v - lo) * scale));
    hist[static_cast<size_t>(b)] += 1.0;
  }
  double total = 0.0, total_sum = 0.0;
  for (int b = 0; b < bins; ++b) {
    total += hist[static_cast<size_t>(b)];
    total_sum += b * hist[static_cast<size_t>(b)];
  }
  double w0 = 0.0, sum0 = 0.0, best = -1.0;
  int best_bin = 0;
  for (int b = 0; b < bins - 1; ++b) {
    w0 += hist[static_cast<size_t>(b)];
    sum0 += b * hist[static_cast<size_t>(b)];
    const double w1 = total - w0;
    if (w0 <= 0.0 || w1 <= 0.0) continue;
    const double m0 = sum0 / w0, m1 = (total_sum - sum0) / w1;
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best) {
      best = between;
      best_bin = b;
    }
  }
  // The upper edge of the last background bin.
  return lo + (best_bin + 1) / scale;
}

Segmentation segment_lumen(const std::vector<float>& phi, const ImageGeometry& g,
                           const SegmentOptions& options) {
  const int threads = resolve_threads(options.threads);
  const std::int64_t nx = g.size[0], ny = g.size[1], nz = g.size[2];
  Segmentation seg;
  PaddedMask& pm = seg.mask;
  pm.size = {nx + 2, ny + 2, nz + 2};
  const std::array<std::int64_t, 3> P = pm.size;
  if (static_cast<double>(P[0]) * P[1] * P[2] >= 4294967295.0)
    fail(options.where, "DimSize", "volume too large to devoxelise (2^32 voxels with padding)");
  pm.inside.assign(static_cast<size_t>(P[0] * P[1] * P[2]), kBackground);
  auto& m = pm.inside;

  // Threshold, in parallel over slices; per-slice counts summed in slice order.
  std::vector<std::int64_t> slice_count(static_cast<size_t>(nz), 0);
  parallel_for(nz, 1, threads, [&](std::int64_t b, std::int64_t e) {
    for (std::int64_t k = b; k < e; ++k) {
      std::int64_t c = 0;
      for (std::int64_t j = 0; j < ny; ++j) {
        const float* src = phi.data() + g.linear_index(0, j, k);
        std::uint8_t* dst = m.data() + pm.index(1, j + 1, k + 1);
        for (std::int64_t i = 0; i < nx; ++i) {
          const std::uint8_t in = src[i] < 0.0f;
          dst[i] = in;
          c += in;
        }
      }
      slice_count[static_cast<size_t>(k)] = c;
    }
  });
  for (auto c : slice_count) seg.counts.threshold_voxels += c;
  if (seg.counts.threshold_voxels == 0)
    fail(options.where, "iso",
         "no voxel lies inside the lumen at this iso value (the segmentation is empty; a duct "
         "thinner than the voxels touches no voxel centre)");

  const Box all{{0, 0, 0}, {P[0] - 1, P[1] - 1, P[2] - 1}};
  Box kept_bounds{{P[0], P[1], P[2]}, {-1, -1, -1}};
  auto is_candidate = [](std::uint8_t v) { return v == kCandidate; };
  auto is_other = [](std::uint8_t v) { return v == kOther; };

  if (options.seed_mm) {
    const Eigen::Vector3d& s = *options.seed_mm;
    if (!s.allFinite()) fail(options.where, "seed", "the seed is not finite");
    const Eigen::Vector3d u = g.index_from_world(s);
    std::array<std::int64_t, 3> v{};
    for (int a = 0; a < 3; ++a) {
      // A seed inside the scan's extent (voxel centres +- half a voxel) is accepted.
      if (!(u[a] >= -0.5 && u[a] <= g.size[static_cast<size_t>(a)] - 0.5))
        fail(options.where, "seed",
             format_point(s) + " lies outside the volume (continuous index " +
                 std::to_string(u[0]) + ", " + std::to_string(u[1]) + ", " + std::to_string(u[2]) +
                 ")");
      v[static_cast<size_t>(a)] = std::clamp<std::int64_t>(std::llround(u[a]), 0, g.size[static_cast<size_t>(a)] - 1);
    }
    std::array<std::int64_t, 3> best{-1, -1, -1};
    if (m[static_cast<size_t>(pm.index(v[0] + 1, v[1] + 1, v[2] + 1))] == kCandidate) {
      best = v;
    } else {
      double best_d = std::numeric_limits<double>::infinity();
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const std::int64_t i = v[0] + dx, j = v[1] + dy, k = v[2] + dz;
            if (!g.contains_index(i, j, k)) continue;
            if (m[static_cast<size_t>(pm.index(i + 1, j + 1, k + 1))] != kCandidate) continue;
            const double d = (g.world_from_index(Eigen::Vector3d(double(i), double(j), double(k))) - s).norm();
            if (d < best_d) {
              best_d = d;
              best = {i, j, k};
            }
          }
    }
    if (best[0] < 0) {
      std::ostringstream what;
      what << format_point(s) << " lies in no lumen component: voxel (" << v[0] << ", " << v[1]
           << ", " << v[2] << ") and its neighbours are background (signed intensity "
           << phi[static_cast<size_t>(g.linear_index(v[0], v[1], v[2]))] << ", lumen is < 0)";
      fail(options.where, "seed", what.str());
    }
    seg.counts.seed_voxel = best;
    seg.counts.component_voxels =
        scanline_fill(m, P, {static_cast<std::int32_t>(best[0] + 1), static_cast<std::int32_t>(best[1] + 1),
                             static_cast<std::int32_t>(best[2] + 1)},
                      is_candidate, kKept, true, all, &kept_bounds);
    seg.counts.components = 1;
    for (std::int64_t n = 0; n < static_cast<std::int64_t>(m.size()); ++n) {
      if (m[static_cast<size_t>(n)] != kCandidate) continue;
      const std::int64_t x = n % P[0], y = (n / P[0]) % P[1], z = n / (P[0] * P[1]);
      scanline_fill(m, P, {static_cast<std::int32_t>(x), static_cast<std::int32_t>(y), static_cast<std::int32_t>(z)},
                    is_candidate, kOther, true, all, nullptr);
      ++seg.counts.components;
    }
  } else {
    std::int64_t best_size = 0;
    Seed best_start{0, 0, 0};
    for (std::int64_t n = 0; n < static_cast<std::int64_t>(m.size()); ++n) {
      if (m[static_cast<size_t>(n)] != kCandidate) continue;
      const Seed st{static_cast<std::int32_t>(n % P[0]), static_cast<std::int32_t>((n / P[0]) % P[1]),
                    static_cast<std::int32_t>(n / (P[0] * P[1]))};
      const std::int64_t c = scanline_fill(m, P, st, is_candidate, kOther, true, all, nullptr);
      ++seg.counts.components;
      if (c > best_size) {
        best_size = c;
        best_start = st;
      }
    }
    seg.counts.component_voxels = scanline_fill(m, P, best_start, is_other, kKept, true, all, &kept_bounds);
  }

  // Holes: background 6-connected to nothing outside the component. Only the component's
  // bounding box widened by one voxel needs filling: beyond it everything is exterior, and the
  // box's shell, free of component voxels, is one connected start region.
  Box box;
  for (int a = 0; a < 3; ++a) {
    box.lo[a] = std::max<std::int64_t>(0, kept_bounds.lo[a] - 1);
    box.hi[a] = std::min<std::int64_t>(P[static_cast<size_t>(a)] - 1, kept_bounds.hi[a] + 1);
  }
  auto not_kept = [](std::uint8_t v) { return v == kBackground || v == kOther; };
  scanline_fill(m, P,
                {static_cast<std::int32_t>(box.lo[0]), static_cast<std::int32_t>(box.lo[1]),
                 static_cast<std::int32_t>(box.lo[2])},
                not_kept, kExterior, false, box, nullptr);

  std::vector<std::int64_t> holes(static_cast<size_t>(P[2]), 0);
  parallel_for(P[2], 1, threads, [&](std::int64_t b, std::int64_t e) {
    for (std::int64_t z = b; z < e; ++z) {
      std::int64_t h = 0;
      const bool zin = z >= box.lo[2] && z <= box.hi[2];
      for (std::int64_t y = 0; y < P[1]; ++y) {
        std::uint8_t* row = m.data() + P[0] * (y + P[1] * z);
        const bool yin = zin && y >= box.lo[1] && y <= box.hi[1];
        for (std::int64_t x = 0; x < P[0]; ++x) {
          const std::uint8_t v = row[x];
          const bool in_box = yin && x >= box.lo[0] && x <= box.hi[0];
          std::uint8_t out = 0;
          if (in_box && v != kExterior) {
            out = 1;
            if (v != kKept) ++h;
          }
          row[x] = out;
        }
      }
      holes[static_cast<size_t>(z)] = h;
    }
  });
  for (auto h : holes) seg.counts.hole_voxels += h;
  seg.counts.kept_voxels = seg.counts.component_voxels + seg.counts.hole_voxels;
  return seg;
}

}  // namespace endoproto
