// The light of an endoscope: a point source at the camera (the fibre bundle beside the lens), so
// the wall straight ahead is bright and the far lumen fades into the dark, as in clinical views.
//
// Model, for a hit at distance r (mm) whose surface normal makes the angle theta with the ray
// (both sides of the wall are lit alike, cos = |cos theta|):
//   E(r, cos) = ambient + gain * cos / (1 + (r / reference_mm)^2)
// Lambert's law with the inverse-square falloff of a point light, tempered near the lens (a
// real fibre light is not a point and never blinds at r -> 0; far away E ~ gain r0^2 cos / r^2).
// The displayed 8-bit value of each channel c (R, G, B) is
//   pixel_c = round(255 * clamp(albedo_c(r) * E, 0, 1) ^ (1 / gamma))
// with albedo(r) = albedo (Colouring::Tissue) or, for Colouring::Depth, the blend of near_albedo
// and far_albedo by min(r / depth_range_mm, 1). A ray that hits nothing is black.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

namespace endoproto::render {

enum class Colouring { Tissue, Depth };

struct Headlight {
  double ambient = 0.03;        // in [0, 1]: the faint glow that keeps shapes readable in the dark
  double gain = 1.0;            // >= 0: exposure of the head-on wall at r = 0
  double reference_mm = 8.0;    // > 0: distance at which the falloff halves; of the order of an
                                // artery's radius, so the nearby wall is well exposed
  double gamma = 2.2;           // > 0: display encoding
  Colouring colouring = Colouring::Tissue;
  std::array<double, 3> albedo{0.95, 0.55, 0.48};       // linear RGB in [0, 1]: pink mucosa
  std::array<double, 3> near_albedo{1.0, 0.70, 0.35};   // Depth colouring at r = 0
  std::array<double, 3> far_albedo{0.30, 0.55, 1.0};    // Depth colouring at r >= depth_range_mm
  double depth_range_mm = 60.0;                         // > 0
};

// Throws FormatError(where, field, ...) on a value out of the ranges above.
void validate_headlight(const Headlight& light, std::string_view where = "light");

// E(r, cos) of the model above.
double headlight_irradiance(const Headlight& light, double distance_mm, double cos_incidence);

// The exact displayed RGB value of a hit (the renderer's tables agree with it within one level).
std::array<std::uint8_t, 3> headlight_pixel(const Headlight& light, double distance_mm,
                                            double cos_incidence);

}  // namespace endoproto::render
