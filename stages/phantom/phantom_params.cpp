#include "stages/phantom/phantom_params.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace endoproto {

namespace {

std::string lower(std::string_view t) {
  std::string s(t);
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

std::string num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

[[noreturn]] void bad(const char* field, const std::string& what) {
  throw std::invalid_argument(std::string(field) + ": " + what);
}

void require_positive(const char* field, double v) {
  if (!std::isfinite(v) || v <= 0.0) bad(field, "must be a finite positive number (got " + num(v) + ")");
}

void require_auto_or_positive(const char* field, double v) {
  if (!std::isfinite(v) || v < 0.0) bad(field, "must be 0 (automatic) or positive (got " + num(v) + ")");
}

}  // namespace

const char* phantom_shape_name(PhantomShape s) {
  switch (s) {
    case PhantomShape::STube: return "s-tube";
    case PhantomShape::Helix: return "helix";
    case PhantomShape::Taper: return "taper";
    case PhantomShape::YBifurcation: return "y-bifurcation";
  }
  return "?";
}

std::optional<PhantomShape> parse_phantom_shape(std::string_view text) {
  const std::string s = lower(text);
  if (s == "s-tube") return PhantomShape::STube;
  if (s == "helix") return PhantomShape::Helix;
  if (s == "taper") return PhantomShape::Taper;
  if (s == "y-bifurcation") return PhantomShape::YBifurcation;
  return std::nullopt;
}

const char* noise_model_name(NoiseModel m) { return m == NoiseModel::Gaussian ? "gaussian" : "rician"; }

std::optional<NoiseModel> parse_noise_model(std::string_view text) {
  const std::string s = lower(text);
  if (s == "gaussian") return NoiseModel::Gaussian;
  if (s == "rician") return NoiseModel::Rician;
  return std::nullopt;
}

void validate_phantom_params(const PhantomParams& p) {
  for (int a = 0; a < 3; ++a)
    if (p.size[a] < 2) bad("size", "every axis needs at least 2 voxels (got " + std::to_string(p.size[a]) + ")");
  for (int a = 0; a < 3; ++a) require_positive("spacing", p.spacing_mm[a]);
  phantom_geometry(p).validate("phantom");
  require_positive("radius", p.radius_mm);
  if (p.shape == PhantomShape::Taper || p.shape == PhantomShape::YBifurcation) require_positive("radius2", p.radius2_mm);
  if (p.shape == PhantomShape::YBifurcation) require_positive("radius3", p.radius3_mm);
  require_auto_or_positive("bend-radius", p.bend_radius_mm);
  require_auto_or_positive("bend-angle", p.bend_angle_deg);
  if (p.bend_angle_deg > 90.0) bad("bend-angle", "must be at most 90 degrees (got " + num(p.bend_angle_deg) + ")");
  require_auto_or_positive("helix-radius", p.helix_radius_mm);
  require_auto_or_positive("pitch", p.helix_pitch_mm);
  require_positive("turns", p.helix_turns);
  if (p.helix_turns > 100.0) bad("turns", "must be at most 100 (got " + num(p.helix_turns) + ")");
  if (!std::isfinite(p.lumen)) bad("lumen", "must be finite");
  if (!std::isfinite(p.background)) bad("background", "must be finite");
  if (!std::isfinite(p.pv_sigma_mm) || p.pv_sigma_mm > 20.0)
    bad("pv-sigma", "must be at most 20 mm (got " + num(p.pv_sigma_mm) + ")");
  if (p.supersampling < 1 || p.supersampling > 16)
    bad("supersampling", "must be 1 to 16 (got " + std::to_string(p.supersampling) + ")");
  if (!std::isfinite(p.bias_amplitude) || p.bias_amplitude < 0.0 || p.bias_amplitude >= 1.0)
    bad("bias", "amplitude must be in [0, 1) (got " + num(p.bias_amplitude) + ")");
  if (!std::isfinite(p.noise_sigma) || p.noise_sigma < 0.0)
    bad("noise", "sigma must be finite and >= 0 (got " + num(p.noise_sigma) + ")");
  if (p.pixel_type != PixelType::Float32 && p.pixel_type != PixelType::UInt16)
    bad("type", std::string("must be float32 or uint16 (got ") + pixel_type_name(p.pixel_type) + ")");
  // The smallest step keeps the truth below a few million points for any accepted volume.
  if (!std::isfinite(p.truth_step_mm) || p.truth_step_mm < 0.01)
    bad("truth-step", "must be at least 0.01 mm (got " + num(p.truth_step_mm) + ")");
  if (p.threads < 0 || p.threads > 1024) bad("threads", "must be 0 (automatic) to 1024 (got " + std::to_string(p.threads) + ")");
}

ImageGeometry phantom_geometry(const PhantomParams& p) {
  ImageGeometry g;
  g.size = p.size;
  g.spacing_mm = p.spacing_mm;
  for (int a = 0; a < 3; ++a) g.origin_mm[a] = -0.5 * double(p.size[a] - 1) * p.spacing_mm[a];
  g.direction.setIdentity();
  return g;
}

double effective_pv_sigma_mm(const PhantomParams& p) {
  return p.pv_sigma_mm < 0.0 ? 0.5 * p.spacing_mm.maxCoeff() : p.pv_sigma_mm;
}

double partial_volume_band_mm(const PhantomParams& p) {
  const double sigma = effective_pv_sigma_mm(p);
  return sigma > 0.0 ? 6.0 * sigma : 0.5 * p.spacing_mm.norm();
}

}  // namespace endoproto
