// endoproto-slices VOLUME --out DIR: axial, coronal and sagittal slices of a volume through
// chosen points, with the lumen mask's contour and the centreline drawn over them, for a case's
// report. Writes DIR/p<k>-<plane>.png and, last, the manifest DIR/slices.json listing them; a
// failed run leaves no manifest.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>
#include <sstream>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/frame.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/report/slice_overlay.hpp"
#include "stages/report/slice_plane.hpp"
#include "stages/report/slice_points.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using namespace endoproto::report;

int main(int argc, char** argv) {
  CLI::App app{
      "Axial, coronal and sagittal slices of a volume through chosen points (radiological "
      "convention: patient right on the image left), with the lumen mask's contour (yellow), the "
      "centreline projected on the plane (cyan, solid where the duct crosses the plane) and "
      "circles of its radius where it pierces the plane (red). Points are LPS mm.",
      "endoproto-slices"};
  cli::CommonFlags common;
  cli::add_common_flags(app, common);
  std::string volume_path, out_dir, mask_path, centreline_path, centreline_frame = "lps";
  std::string points = "arc:0.5", planes_text = "axial,coronal,sagittal", window_text;
  int size = 480;
  app.add_option("volume", volume_path, "Volume (.mha .mhd .nrrd .nhdr .nii .nii.gz, slice folder, DICOM folder)")
      ->required();
  app.add_option("--out", out_dir, "Output folder: p<k>-<plane>.png and slices.json")->required();
  app.add_option("--mask", mask_path, "Lumen mask (non-zero inside), any volume encoding, any grid");
  app.add_option("--centreline", centreline_path, "Centreline (.vtp .csv .json .mrk.json)");
  app.add_option("--centreline-frame", centreline_frame, "Frame of a centreline file that records none")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  app.add_option("--points", points,
                 "';'-separated points: X,Y,Z (LPS mm) | source | bifurcations | arc:F (fraction F of the "
                 "arc from the source to the farthest end) | a .mrk.json, .csv or .fcsv file of points")
      ->capture_default_str();
  app.add_option("--planes", planes_text, "Comma-separated planes among axial, coronal, sagittal")
      ->capture_default_str();
  app.add_option("--size", size, "Pixels along the longer image side")->check(CLI::Range(16, 8192))->capture_default_str();
  app.add_option("--window", window_text, "Grey window LOW,HIGH (default: 0.5 and 99.5 percentiles)");
  std::string series;
  cli::add_series_flag(app, series);

  return cli::run(app, argc, argv, [&] {
    std::vector<PlaneKind> planes;
    {
      std::stringstream ss(planes_text);
      std::string item;
      while (std::getline(ss, item, ',')) {
        if (item == "axial") planes.push_back(PlaneKind::Axial);
        else if (item == "coronal") planes.push_back(PlaneKind::Coronal);
        else if (item == "sagittal") planes.push_back(PlaneKind::Sagittal);
        else throw cli::UsageError("--planes: '" + item + "' is not axial, coronal or sagittal");
      }
      if (planes.empty()) throw cli::UsageError("--planes: no plane given");
    }
    std::optional<GreyWindow> window;
    if (!window_text.empty()) {
      double lo = 0, hi = 0;
      char comma = 0, extra = 0;
      std::istringstream ws(window_text);
      if (!(ws >> lo >> comma >> hi) || comma != ',' || (ws >> extra) || !(hi > lo))
        throw cli::UsageError("--window: expected LOW,HIGH with LOW < HIGH, got '" + window_text + "'");
      window = GreyWindow{lo, hi};
    }

    VolumeReadOptions read_options;
    read_options.dicom_series = series;
    const Volume volume = read_volume(volume_path, read_options);
    std::optional<Volume> mask;
    if (!mask_path.empty()) mask = read_volume(mask_path);
    std::optional<Centreline> centreline;
    if (!centreline_path.empty()) {
      CentrelineReadOptions co;
      co.file_frame = *parse_frame(centreline_frame);
      centreline = read_centreline(centreline_path, co);
    }
    std::vector<NamedPoint> named;
    try {
      named = resolve_points(points, centreline ? &*centreline : nullptr, "--points");
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    }
    if (named.empty()) throw cli::UsageError("--points: '" + points + "' names no point");
    if (!window) window = percentile_window(volume);

    std::error_code ec;
    fs::create_directories(out_dir, ec);
    if (ec) fail(out_dir, "--out", "cannot create the folder: " + ec.message());
    nlohmann::json manifest;
    manifest["format"] = "endoproto-slices";
    manifest["version"] = 1;
    manifest["frame"] = "LPS";
    manifest["volume"] = volume_path;
    manifest["mask"] = mask_path.empty() ? nlohmann::json(nullptr) : nlohmann::json(mask_path);
    manifest["centreline"] = centreline_path.empty() ? nlohmann::json(nullptr) : nlohmann::json(centreline_path);
    manifest["window"] = {window->low, window->high};
    manifest["slices"] = nlohmann::json::array();
    for (std::size_t k = 0; k < named.size(); ++k) {
      for (PlaneKind kind : planes) {
        const SlicePlane plane = make_slice_plane(volume.geometry, kind, named[k].position_mm, size);
        SliceOverlay o;
        o.mask = mask ? &*mask : nullptr;
        o.centreline = centreline ? &*centreline : nullptr;
        o.point_mm = named[k].position_mm;
        SliceStats stats;
        const RgbImage image = draw_slice(volume, plane, *window, o, &stats);
        const std::string name = "p" + std::to_string(k) + "-" + plane_name(kind) + ".png";
        write_file_atomic(fs::path(out_dir) / name, encode_png(image));
        const Eigen::Vector3d& p = named[k].position_mm;
        manifest["slices"].push_back({{"file", name},
                                      {"point", k},
                                      {"spec", named[k].spec},
                                      {"position_mm", {p.x(), p.y(), p.z()}},
                                      {"plane", plane_name(kind)},
                                      {"width", image.width},
                                      {"height", image.height},
                                      {"pixel_mm", plane.pixel_mm},
                                      {"centreline_crossings", stats.centreline_crossings},
                                      {"mask_area_mm2", static_cast<double>(stats.mask_pixels) * plane.pixel_mm * plane.pixel_mm}});
      }
    }
    const fs::path manifest_path = fs::path(out_dir) / "slices.json";
    write_file_atomic(manifest_path, manifest.dump(2) + "\n");
    cli::log_event("output", {{"kind", "slices"}, {"path", manifest_path.string()}});
    if (!common.quiet)
      std::printf("endoproto-slices: %zu slices through %zu points -> %s\n", manifest["slices"].size(), named.size(),
                  manifest_path.c_str());
    return 0;
  });
}
