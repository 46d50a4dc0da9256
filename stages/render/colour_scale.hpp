// Colour scales of the overview pictures: a scalar (a centreline radius in mm, a contact force in
// N) mapped linearly onto a perceptually uniform colour map. The maps are matplotlib's viridis
// (radii) and plasma (forces), sampled at 17 evenly spaced points and interpolated linearly in
// sRGB between them (within 6 levels of 255 of the originals); the colour bar drawn beside a
// picture uses the same function, so a pixel's colour reads back to its value.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

namespace endoproto::render {

enum class ColourMap { Viridis, Plasma };

struct ColourScale {
  ColourMap map = ColourMap::Viridis;
  double lo = 0.0;  // value at the bottom of the map
  double hi = 1.0;  // value at the top; > lo
};

// Throws FormatError(where, "range", ...) unless lo and hi are finite and lo < hi.
void validate_colour_scale(const ColourScale& scale, std::string_view where = "colour scale");

// Position of `value` on the map, clamped to [0, 1]: (value - lo) / (hi - lo).
double scale_fraction(const ColourScale& scale, double value);

// sRGB colour of the map at fraction f in [0, 1] (clamped), and of a value on the scale.
std::array<std::uint8_t, 3> map_colour(ColourMap map, double f);
std::array<std::uint8_t, 3> scale_colour(const ColourScale& scale, double value);

}  // namespace endoproto::render
