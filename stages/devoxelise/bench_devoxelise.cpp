// endoproto-bench-devoxelise: times the devoxelise kernels one by one, warm, for
// scripts/bench-devoxelise (which sets them beside VTK and scipy run the same way: in one
// process, the faster of `--repeat` runs). Prints one JSON object on stdout:
//   {"segment_s", "isosurface_s", "band_s", "distance_s", "faces", "grid_points", "threads"}
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "formats/volume_io/volume_io.hpp"
#include "stages/devoxelise/isosurface.hpp"
#include "stages/devoxelise/narrow_band.hpp"
#include "stages/devoxelise/segment.hpp"
#include "stages/devoxelise/signed_distance.hpp"

using namespace endoproto;
using Clock = std::chrono::steady_clock;

namespace {

// The fastest of `repeat` runs of f. `release` runs untimed before each run and drops the previous
// run's result, so that a run can reuse its memory as the peers' filters do (a new VTK filter
// replaces the old one, whose output is freed, before it runs): otherwise the second run still
// pays the page faults of a fresh output beside the first one's.
template <class F, class R>
double best_of(int repeat, F&& f, R&& release) {
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < repeat; ++r) {
    release();
    const auto t0 = Clock::now();
    f();
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Time the devoxelise kernels (segment, iso-surface, exact band, EDT) on a volume, warm.",
               "endoproto-bench-devoxelise"};
  std::string input, inside = "above", seed_text;
  double iso = 0.0, smooth = 0.0;
  int threads = 0, repeat = 2;
  app.add_option("input", input, "Volume")->required();
  app.add_option("--iso", iso, "Iso value")->required();
  app.add_option("--inside", inside, "above or below")->check(CLI::IsMember({"above", "below"}))->capture_default_str();
  app.add_option("--smooth", smooth, "Gaussian sigma, mm, applied once before timing")->capture_default_str();
  app.add_option("--seed", seed_text, "X,Y,Z mm (LPS)");
  app.add_option("--threads", threads, "Threads (0 = all cores)")->capture_default_str();
  app.add_option("--repeat", repeat, "Runs per kernel; the fastest is reported")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    threads = resolve_threads(threads);
    Volume v = read_volume(input);
    const ImageGeometry g = v.geometry;
    std::vector<float> f = v.to_float32();
    v = Volume{};
    gaussian_smooth(f, g, smooth, threads);
    to_signed_field(f, iso, inside == "below" ? InsideSide::Below : InsideSide::Above, threads);
    SegmentOptions so;
    so.threads = threads;
    so.where = input;
    if (!seed_text.empty()) {
      std::stringstream s(seed_text);
      Eigen::Vector3d p;
      char comma;
      s >> p.x() >> comma >> p.y() >> comma >> p.z();
      so.seed_mm = p;
    }
    Segmentation seg;
    const double t_segment = best_of(repeat, [&] { seg = segment_lumen(f, g, so); }, [&] { seg = Segmentation{}; });
    SurfaceMesh mesh;
    const double t_iso = best_of(repeat, [&] { mesh = extract_isosurface(f, g, seg.mask, threads); }, [&] { mesh = SurfaceMesh{}; });

    const ImageGeometry G = distance_grid_geometry(g, std::nullopt);
    const double band_mm = 3.0 * G.spacing_mm.maxCoeff();
    std::vector<std::uint8_t> cls;
    BandPoints band;
    double t_band = std::numeric_limits<double>::infinity();
    for (int r = 0; r < repeat; ++r) {
      cls = seg.mask.inside;  // the band marks its points in the classes: start afresh
      band = BandPoints{};
      const auto t0 = Clock::now();
      const MeshDistance md(mesh, threads);
      BandOptions bo;
      bo.band_mm = band_mm;
      bo.sign_from_mask = true;
      bo.threads = threads;
      correct_narrow_band(md, mesh, G, cls, band, bo);
      t_band = std::min(t_band, std::chrono::duration<double>(Clock::now() - t0).count());
    }
    std::vector<float> distance;
    const double t_distance = best_of(repeat, [&] { propagate_signed_distance(G, cls, band, distance, threads); }, [&] { distance = {}; });

    nlohmann::json j = {{"segment_s", t_segment},   {"isosurface_s", t_iso},
                        {"band_s", t_band},         {"distance_s", t_distance},
                        {"faces", mesh.faces.size()}, {"grid_points", G.voxel_count()},
                        {"threads", threads}};
    std::cout << j.dump() << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "endoproto-bench-devoxelise: " << e.what() << "\n";
    return 1;
  }
}
