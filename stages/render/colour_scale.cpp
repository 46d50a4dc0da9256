#include "stages/render/colour_scale.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "formats/error.hpp"

namespace endoproto::render {

namespace {

using Table = std::array<std::array<std::uint8_t, 3>, 17>;

// matplotlib.colormaps[name](i / 16) * 255, rounded, i = 0..16.
constexpr Table kViridis{{{68, 1, 84},    {72, 24, 106},  {71, 45, 123},  {66, 64, 134},  {59, 82, 139},
                          {51, 99, 141},  {44, 114, 142}, {38, 130, 142}, {33, 145, 140}, {31, 160, 136},
                          {40, 174, 128}, {63, 188, 115}, {94, 201, 98},  {132, 212, 75}, {173, 220, 48},
                          {216, 226, 25}, {253, 231, 37}}};
constexpr Table kPlasma{{{13, 8, 135},   {49, 5, 151},   {76, 2, 161},   {102, 0, 167},  {126, 3, 168},
                         {149, 17, 161}, {170, 35, 149}, {188, 53, 135}, {204, 71, 120}, {218, 90, 106},
                         {230, 108, 92}, {240, 128, 78}, {248, 149, 64}, {253, 172, 51}, {253, 197, 39},
                         {248, 223, 37}, {240, 249, 33}}};

}  // namespace

void validate_colour_scale(const ColourScale& s, std::string_view where) {
  if (!std::isfinite(s.lo) || !std::isfinite(s.hi) || !(s.lo < s.hi))
    fail(where, "range", "needs finite lo < hi (got " + std::to_string(s.lo) + ", " + std::to_string(s.hi) + ")");
}

double scale_fraction(const ColourScale& s, double value) {
  if (!std::isfinite(value)) return 0.0;
  return std::clamp((value - s.lo) / (s.hi - s.lo), 0.0, 1.0);
}

std::array<std::uint8_t, 3> map_colour(ColourMap map, double f) {
  const Table& t = map == ColourMap::Viridis ? kViridis : kPlasma;
  const double x = std::clamp(std::isfinite(f) ? f : 0.0, 0.0, 1.0) * 16.0;
  const int i = std::min(static_cast<int>(x), 15);
  const double w = x - i;
  std::array<std::uint8_t, 3> out{};
  for (std::size_t c = 0; c < 3; ++c) {
    const double v = (1.0 - w) * t[static_cast<std::size_t>(i)][c] + w * t[static_cast<std::size_t>(i + 1)][c];
    out[c] = static_cast<std::uint8_t>(std::lround(v));
  }
  return out;
}

std::array<std::uint8_t, 3> scale_colour(const ColourScale& s, double value) {
  return map_colour(s.map, scale_fraction(s, value));
}

}  // namespace endoproto::render
