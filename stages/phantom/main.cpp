// endoproto-phantom: writes a synthetic MRI-like duct phantom and its truth centreline.
#include <CLI/CLI.hpp>

#include <array>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/file_io.hpp"
#include "formats/frame.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/common/triple.hpp"
#include "stages/phantom/phantom.hpp"

namespace fs = std::filesystem;
using namespace endoproto;

namespace {

// "N" (all three axes) or "A,B,C".
std::string triple_message(const std::string& text, std::optional<std::string_view> item) {
  if (item) return "'" + std::string(*item) + "' is not a number";
  return "expected one value or three separated by commas (got '" + text + "')";
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Writes a synthetic MRI-like duct phantom (bright lumen, partial-volume edges, smooth bias,\n"
      "noise) and its exact truth centreline. The volume is in LPS mm with identity direction,\n"
      "centred on the origin. Presets: samples/phantoms/*.ini via --config.",
      "endoproto-phantom"};
  app.set_config("--config", "", "Read options from a preset file (INI/TOML: option = value)");

  PhantomParams p;
  std::string shape, out, truth, size_text = "128", spacing_text = "0.5", type = "float32", frame = "lps";
  std::string noise_model = "gaussian";
  bool slices = false;

  app.add_option("--shape", shape, "s-tube | helix | taper | y-bifurcation")->required();
  app.add_option("--out", out, "Volume file (.mha .mhd .nrrd .nhdr .nii .nii.gz), or a folder with --slices")
      ->required();
  app.add_flag("--slices", slices, "Write --out as a folder of 16-bit PNG slices (implies --type uint16)");
  app.add_option("--truth", truth, "Truth centreline base name: writes BASE.vtp and BASE.csv")->required();
  app.add_option("--size", size_text, "Voxels: N or NX,NY,NZ")->capture_default_str();
  app.add_option("--spacing", spacing_text, "Voxel spacing (mm): S or SX,SY,SZ")->capture_default_str();
  app.add_option("--radius", p.radius_mm, "Tube radius (mm); taper: radius at the -z border; Y: trunk")
      ->capture_default_str();
  app.add_option("--radius2", p.radius2_mm, "Taper: radius at the +z border (mm); Y: branch 1 (+x)")
      ->capture_default_str();
  app.add_option("--radius3", p.radius3_mm, "Y: branch 2 (-x) radius (mm)")->capture_default_str();
  app.add_option("--bend-radius", p.bend_radius_mm, "S-tube / Y arc bend radius (mm), 0 = from the volume size")
      ->capture_default_str();
  app.add_option("--bend-angle", p.bend_angle_deg, "S-tube / Y arc angle (degrees), 0 = 60 (S) or 45 (Y)")
      ->capture_default_str();
  app.add_option("--helix-radius", p.helix_radius_mm, "Helix radius (mm), 0 = from the volume size")
      ->capture_default_str();
  app.add_option("--pitch", p.helix_pitch_mm, "Helix pitch (mm per turn), 0 = from the volume size")
      ->capture_default_str();
  app.add_option("--turns", p.helix_turns, "Helix turns")->capture_default_str();
  app.add_flag("--blind-end", p.blind_end, "Y: branch 2 ends inside the volume with a rounded cap");
  app.add_option("--lumen", p.lumen, "Lumen intensity")->capture_default_str();
  app.add_option("--background", p.background, "Background intensity")->capture_default_str();
  app.add_option("--pv-sigma", p.pv_sigma_mm,
                 "Partial-volume edge sigma (mm): erfc edge; -1 = half the largest spacing; 0 = hard wall "
                 "box-filtered by supersampling")
      ->capture_default_str();
  app.add_option("--supersampling", p.supersampling, "Sub-samples per axis for --pv-sigma 0")->capture_default_str();
  app.add_option("--bias", p.bias_amplitude, "Smooth multiplicative bias amplitude (0.2 = +-20%)")
      ->capture_default_str();
  app.add_option("--noise", p.noise_sigma, "Noise standard deviation (intensity units)")->capture_default_str();
  app.add_option("--noise-model", noise_model, "gaussian | rician")->capture_default_str();
  app.add_option("--seed", p.seed, "Seed of noise and bias")->capture_default_str();
  app.add_option("--type", type, "Voxel type: float32 | uint16 (rounded, clamped)")->capture_default_str();
  app.add_option("--frame", frame, "Frame of the truth files: lps | ras")->capture_default_str();
  app.add_option("--truth-step", p.truth_step_mm, "Truth sampling step along the curve (mm)")->capture_default_str();
  app.add_option("--threads", p.threads, "Worker threads, 0 = all hardware threads")->capture_default_str();

  cli::CommonFlags common;
  cli::add_common_flags(app, common);
  return cli::run(app, argc, argv, [&]() -> int {
    const auto s = parse_phantom_shape(shape);
    if (!s) throw cli::UsageError("--shape: unknown shape '" + shape + "' (expected s-tube, helix, taper, y-bifurcation)");
    p.shape = *s;
    p.size = cli::parse_triple<std::int64_t>("--size", size_text, triple_message, true);
    const auto sp = cli::parse_triple<double>("--spacing", spacing_text, triple_message, true);
    p.spacing_mm = Eigen::Vector3d(sp[0], sp[1], sp[2]);
    const auto nm = parse_noise_model(noise_model);
    if (!nm) throw cli::UsageError("--noise-model: expected gaussian or rician (got '" + noise_model + "')");
    p.noise_model = *nm;
    const std::string t = lower(type);
    const bool type_given = app.count("--type") > 0;
    if (t == "float32") p.pixel_type = PixelType::Float32;
    else if (t == "uint16") p.pixel_type = PixelType::UInt16;
    else throw cli::UsageError("--type: expected float32 or uint16 (got '" + type + "')");
    if (slices) {
      if (type_given && p.pixel_type == PixelType::Float32)
        throw cli::UsageError("--slices: PNG slices hold integers; use --type uint16");
      p.pixel_type = PixelType::UInt16;
    }
    const auto f = parse_frame(frame);
    if (!f) throw cli::UsageError("--frame: expected lps or ras (got '" + frame + "')");

    // A base name given with one of the truth extensions names the same pair of files.
    fs::path base(truth);
    const std::string ext = file_extension(base);
    if (ext == ".vtp" || ext == ".csv") base.replace_extension();
    const fs::path truth_vtp = fs::path(base).concat(".vtp");
    const fs::path truth_csv = fs::path(base).concat(".csv");

    const Phantom ph = make_phantom(p);

    const fs::path out_path(out);
    if (slices) {
      fs::create_directories(out_path);
      write_slice_stack(out_path, ph.volume);
    } else {
      if (out_path.has_parent_path()) fs::create_directories(out_path.parent_path());
      write_volume(out_path, ph.volume);
    }
    if (base.has_parent_path()) fs::create_directories(base.parent_path());
    CentrelineWriteOptions copt;
    copt.file_frame = *f;
    write_centreline(truth_vtp, ph.truth, copt);
    write_centreline(truth_csv, ph.truth, copt);
    std::cout << out_path.string() << "\n" << truth_vtp.string() << "\n" << truth_csv.string() << "\n";
    cli::log_event("output", {{"kind", "volume"}, {"path", out_path.string()}});
    cli::log_event("output", {{"kind", "truth"}, {"path", truth_vtp.string()}});
    cli::log_event("output", {{"kind", "truth"}, {"path", truth_csv.string()}});
    return 0;
  });
}
