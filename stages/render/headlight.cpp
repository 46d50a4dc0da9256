#include "stages/render/headlight.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "formats/error.hpp"

namespace endoproto::render {

static void check_range(double v, double lo, double hi, std::string_view where, const char* field) {
  if (!(v >= lo && v <= hi))
    fail(where, field, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "] (got " +
                           std::to_string(v) + ")");
}

static void check_positive(double v, std::string_view where, const char* field) {
  if (!(v > 0.0) || !std::isfinite(v))
    fail(where, field, "must be positive and finite (got " + std::to_string(v) + ")");
}

void validate_headlight(const Headlight& l, std::string_view where) {
  check_range(l.ambient, 0.0, 1.0, where, "ambient");
  if (!(l.gain >= 0.0) || !std::isfinite(l.gain)) fail(where, "gain", "must be finite and >= 0");
  check_positive(l.reference_mm, where, "reference_mm");
  check_positive(l.gamma, where, "gamma");
  check_positive(l.depth_range_mm, where, "depth_range_mm");
  for (int c = 0; c < 3; ++c) {
    check_range(l.albedo[static_cast<std::size_t>(c)], 0.0, 1.0, where, "albedo");
    check_range(l.near_albedo[static_cast<std::size_t>(c)], 0.0, 1.0, where, "near_albedo");
    check_range(l.far_albedo[static_cast<std::size_t>(c)], 0.0, 1.0, where, "far_albedo");
  }
}

double headlight_irradiance(const Headlight& l, double r, double cos_incidence) {
  const double q = r / l.reference_mm;
  return l.ambient + l.gain * std::abs(cos_incidence) / (1.0 + q * q);
}

std::array<std::uint8_t, 3> headlight_pixel(const Headlight& l, double r, double cos_incidence) {
  const double e = headlight_irradiance(l, r, cos_incidence);
  const double w = std::clamp(r / l.depth_range_mm, 0.0, 1.0);
  std::array<std::uint8_t, 3> out{};
  for (std::size_t c = 0; c < 3; ++c) {
    const double a = l.colouring == Colouring::Tissue
                         ? l.albedo[c]
                         : (1.0 - w) * l.near_albedo[c] + w * l.far_albedo[c];
    const double v = std::pow(std::clamp(a * e, 0.0, 1.0), 1.0 / l.gamma);
    out[c] = static_cast<std::uint8_t>(std::lround(255.0 * v));
  }
  return out;
}

}  // namespace endoproto::render
