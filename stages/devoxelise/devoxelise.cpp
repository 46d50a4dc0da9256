#include "stages/devoxelise/devoxelise.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "formats/error.hpp"
#include "formats/limits.hpp"
#include "stages/devoxelise/number_text.hpp"
#include "stages/devoxelise/signed_distance.hpp"

namespace endoproto {

namespace {

std::string number(double v) { return number_text(v, 7); }

struct FiniteRange {
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();
  std::int64_t non_finite = 0;
  std::int64_t first_non_finite = -1;
};

// Range of the finite values and the non-finite ones, in parallel over blocks merged in order.
FiniteRange finite_range(const std::vector<float>& v, int threads) {
  const std::int64_t n = static_cast<std::int64_t>(v.size());
  const std::int64_t block = 1 << 22;
  const std::int64_t blocks = (n + block - 1) / block;
  std::vector<FiniteRange> part(static_cast<size_t>(blocks));
  parallel_for(blocks, 1, threads, [&](std::int64_t b, std::int64_t e) {
    for (std::int64_t q = b; q < e; ++q) {
      FiniteRange r;
      float lo = std::numeric_limits<float>::infinity(), hi = -lo;
      const std::int64_t begin = q * block, end = std::min(n, (q + 1) * block);
      // Branch-free so that it vectorises; |x| <= FLT_MAX is false for NaN and infinities.
      int bad = 0;
      for (std::int64_t i = begin; i < end; ++i) {
        const float x = v[static_cast<size_t>(i)];
        bad |= !(std::fabs(x) <= std::numeric_limits<float>::max());
        lo = x < lo ? x : lo;
        hi = x > hi ? x : hi;
      }
      if (bad) {
        lo = std::numeric_limits<float>::infinity();
        hi = -lo;
        for (std::int64_t i = begin; i < end; ++i) {
          const float x = v[static_cast<size_t>(i)];
          if (!std::isfinite(x)) {
            if (r.first_non_finite < 0) r.first_non_finite = i;
            ++r.non_finite;
            continue;
          }
          lo = std::min(lo, x);
          hi = std::max(hi, x);
        }
      }
      r.min = lo;
      r.max = hi;
      part[static_cast<size_t>(q)] = r;
    }
  });
  FiniteRange all;
  for (const auto& r : part) {
    all.min = std::min(all.min, r.min);
    all.max = std::max(all.max, r.max);
    if (all.first_non_finite < 0) all.first_non_finite = r.first_non_finite;
    all.non_finite += r.non_finite;
  }
  return all;
}

}  // namespace

DevoxeliseResult devoxelise(Volume volume, const DevoxeliseParams& params, const ProgressFn& progress) {
  const std::string& where = params.where;
  validate_volume(volume, where);
  DevoxeliseResult result;
  DevoxeliseReport& rep = result.report;
  StepClock clock(rep.timings, progress);
  const ImageGeometry scan = volume.geometry;
  rep.scan = scan;
  rep.pixel_type = volume.pixel_type();
  rep.threads = resolve_threads(params.threads);
  rep.inside = params.inside;
  rep.seed_mm = params.seed_mm;
  rep.smooth_sigma_mm = params.smooth_sigma_mm;
  const int threads = rep.threads;

  // Intensities as float32, reusing the caller's buffer when it already is one.
  clock.start("convert");
  std::vector<float> f;
  if (volume.pixel_type() == PixelType::Float32)
    f = std::move(volume.as<float>());
  else
    f = volume.to_float32();
  volume.voxels = std::vector<std::uint8_t>{};
  const FiniteRange range = finite_range(f, threads);
  if (range.non_finite > 0) {
    const std::int64_t at = range.first_non_finite;
    const std::int64_t i = at % scan.size[0], j = (at / scan.size[0]) % scan.size[1],
                       k = at / (scan.size[0] * scan.size[1]);
    fail(where, "voxels",
         std::to_string(range.non_finite) + " voxel(s) are NaN or infinite, the first at (" + std::to_string(i) +
             ", " + std::to_string(j) + ", " + std::to_string(k) + ")");
  }
  rep.data_min = range.min;
  rep.data_max = range.max;
  clock.stop();

  const bool seeded = !params.seeds_mm.empty();
  if (seeded && (params.iso || params.seed_mm))
    fail(where, "seeds", "a seeded segmentation takes neither an iso value nor a single seed");
  if (seeded) {
    // The seeded method models the intensities itself.
  } else if (params.iso) {
    const double iso = *params.iso;
    if (!std::isfinite(iso) || iso < rep.data_min || iso > rep.data_max)
      fail(where, "iso",
           number(iso) + " lies outside the data range [" + number(rep.data_min) + ", " + number(rep.data_max) + "]");
  } else if (!(rep.data_max > rep.data_min)) {
    fail(where, "iso", "the volume is constant (" + number(rep.data_min) + "): no threshold separates a lumen");
  }
  if (!(params.smooth_sigma_mm >= 0.0) || !std::isfinite(params.smooth_sigma_mm))
    fail(where, "smooth", "sigma must be a finite number >= 0 mm, got " + number(params.smooth_sigma_mm));

  // Grid and band, checked before the work.
  if (params.grid_spacing_mm && !(*params.grid_spacing_mm > 0.0 && std::isfinite(*params.grid_spacing_mm)))
    fail(where, "grid-spacing", "must be > 0 mm, got " + number(*params.grid_spacing_mm));
  const ImageGeometry grid = distance_grid_geometry(scan, params.grid_spacing_mm);
  if (!voxel_count_within(grid.size[0], grid.size[1], grid.size[2], default_limits().max_voxels) ||
      grid.size[0] > 65535 || grid.size[1] > 65535)
    fail(where, "grid-spacing",
         "the grid would have " + std::to_string(grid.size[0]) + " x " + std::to_string(grid.size[1]) + " x " +
             std::to_string(grid.size[2]) + " points, above the limit");
  rep.grid = grid;
  rep.grid_is_scan_grid = !params.grid_spacing_mm ||
                          (grid.spacing_mm - scan.spacing_mm).cwiseAbs().maxCoeff() <= 1e-9 * scan.spacing_mm.maxCoeff();
  if (rep.grid_is_scan_grid) {
    rep.grid.spacing_mm = scan.spacing_mm;
    for (int a = 0; a < 3; ++a) rep.grid.size[static_cast<size_t>(a)] = scan.size[static_cast<size_t>(a)] + 2;
  }
  // The band must reach every grid point's nearest lattice neighbour of the wall (half a grid
  // cell's diagonal), so that a band point is always nearer than any other seed; on a resampled
  // grid also half a scan cell's diagonal, beyond which the nearest scan voxel's side is right.
  double min_band = 0.5 * rep.grid.spacing_mm.norm();
  if (!rep.grid_is_scan_grid) min_band = std::max(min_band, 0.5 * scan.spacing_mm.norm());
  rep.band_mm = params.band_mm ? *params.band_mm : std::max(3.0 * rep.grid.spacing_mm.maxCoeff(), min_band);
  if (!(rep.band_mm >= min_band) || !std::isfinite(rep.band_mm))
    fail(where, "band",
         number(rep.band_mm) + " mm is narrower than half a voxel's diagonal (" + number(min_band) +
             " mm), the least that keeps the grid exact at the wall");
  if (seeded) {
    clock.start("seeded");
    SeededSegmentOptions so;
    so.seeds_mm = params.seeds_mm;
    so.window = params.window;
    if (params.smooth_sigma_mm > 0.0) so.smooth_sigma_mm = params.smooth_sigma_mm;
    rep.smooth_sigma_mm = so.smooth_sigma_mm;
    so.threads = threads;
    so.where = where;
    rep.seeded.emplace();
    std::vector<float> phi = seeded_lumen_field(f, scan, so, &*rep.seeded);
    f.swap(phi);
    rep.iso = rep.seeded->model.edge;
    clock.stop();
  } else if (params.smooth_sigma_mm > 0.0) {
    clock.start("smooth");
    gaussian_smooth(f, scan, params.smooth_sigma_mm, threads);
    clock.stop();
  }
  if (seeded) {
    // f is already the signed field.
  } else if (params.iso) {
    rep.iso = *params.iso;
  } else {
    clock.start("otsu");
    rep.iso = otsu_threshold(f);
    rep.iso_from_otsu = true;
    clock.stop();
  }
  if (!seeded) to_signed_field(f, rep.iso, params.inside, threads);

  clock.start("segment");
  SegmentOptions so;  // with seeds, the seeded field's one negative set holds them all
  so.seed_mm = seeded ? std::optional<Eigen::Vector3d>(params.seeds_mm[0]) : params.seed_mm;
  so.threads = threads;
  so.where = where;
  Segmentation seg = segment_lumen(f, scan, so);
  rep.counts = seg.counts;
  rep.voxel_volume_mm3 = scan.spacing_mm.prod();
  rep.lumen_volume_mm3 = static_cast<double>(seg.counts.kept_voxels) * rep.voxel_volume_mm3;
  result.mask = seg.mask.to_volume(scan);
  clock.stop();

  clock.start("isosurface");
  result.mesh = extract_isosurface(f, scan, seg.mask, threads, &rep.isosurface, progress);
  std::vector<float>().swap(f);
  clock.stop();

  if (params.cleanup) {
    clock.start("cleanup");
    rep.cleanup = cleanup_mesh(result.mesh, params.cleanup_options);
    clock.stop();
  }

  clock.start("measure");
  rep.mesh = measure_mesh(result.mesh);
  clock.stop();
  if (!rep.mesh.closed_manifold())
    fail(where, "mesh",
         "the surface is not a closed 2-manifold (" + std::to_string(rep.mesh.boundary_edges) + " boundary, " +
             std::to_string(rep.mesh.nonmanifold_edges) + " non-manifold, " +
             std::to_string(rep.mesh.misoriented_edges) + " misoriented edges; " +
             std::to_string(rep.mesh.degenerate_faces) + " degenerate faces)");

  // Classes of the grid points: inside bit from the mask (the padded mask is the grid itself
  // when not resampled; otherwise the nearest padded voxel, which is right beyond the band).
  clock.start("band");
  std::vector<std::uint8_t> cls;
  const ImageGeometry& G = rep.grid;
  if (rep.grid_is_scan_grid) {
    cls = std::move(seg.mask.inside);
  } else {
    cls.assign(static_cast<size_t>(G.voxel_count()), 0);
    const std::array<std::int64_t, 3> P = seg.mask.size;
    const Eigen::Matrix3d to_scan = scan.world_from_index_linear().inverse() * G.world_from_index_linear();
    const Eigen::Vector3d scan_of_origin = scan.index_from_world(G.origin_mm);
    parallel_for(G.size[2], 1, threads, [&](std::int64_t b, std::int64_t e) {
      for (std::int64_t k = b; k < e; ++k)
        for (std::int64_t j = 0; j < G.size[1]; ++j)
          for (std::int64_t i = 0; i < G.size[0]; ++i) {
            const Eigen::Vector3d u = scan_of_origin + to_scan * Eigen::Vector3d(double(i), double(j), double(k));
            std::int64_t p[3];
            for (int a = 0; a < 3; ++a)
              p[a] = std::clamp<std::int64_t>(std::llround(u[a]) + 1, 0, P[static_cast<size_t>(a)] - 1);
            cls[static_cast<size_t>(G.linear_index(i, j, k))] =
                seg.mask.inside[static_cast<size_t>(seg.mask.index(p[0], p[1], p[2]))];
          }
    });
    std::vector<std::uint8_t>().swap(seg.mask.inside);
  }
  BandPoints band;
  {
    const MeshDistance to_mesh(result.mesh, threads);
    BandOptions bo;
    bo.band_mm = rep.band_mm;
    bo.sign_from_mask = rep.grid_is_scan_grid;
    bo.mask_reliable_beyond_mm = rep.grid_is_scan_grid ? 0.0 : 0.5 * scan.spacing_mm.norm();
    bo.threads = threads;
    rep.band = correct_narrow_band(to_mesh, result.mesh, G, cls, band, bo, progress);
  }
  clock.stop();

  clock.start("distance");
  std::vector<float> distance;
  const DistanceStats ds = propagate_signed_distance(G, cls, band, distance, threads, progress);
  std::vector<std::uint8_t>().swap(cls);
  band = BandPoints{};
  if (ds.unseeded > 0) fail(where, "grid", "the distance transform left points without a finite value");
  rep.grid_min_mm = ds.min_mm;
  rep.grid_max_mm = ds.max_mm;
  clock.stop();

  result.grid.geometry = G;
  result.grid.distance_mm = std::move(distance);
  return result;
}

}  // namespace endoproto
