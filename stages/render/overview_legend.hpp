// The 2D parts of an overview picture, drawn with OpenCV beside the ray-cast view: a vertical
// colour bar of the scale (bottom = lo, top = hi) with five labelled ticks and a title, in a
// strip on the right, and captions in the lower-left corners of the view's panels.
#pragma once

#include <string>
#include <vector>

#include "stages/render/colour_scale.hpp"
#include "stages/render/renderer.hpp"

namespace endoproto::render {

struct Caption {
  int x = 0;         // left edge of the panel it belongs to, pixels
  std::string text;  // e.g. "t = 1.250 s"
};

struct Legend {
  ColourScale scale;
  std::string title;              // e.g. "radius (mm)"
  std::vector<Caption> captions;  // each drawn in the lower-left corner of its panel
};

// Width of the legend strip for a picture `width` pixels wide: a sixth of it, within [72, 200].
int legend_strip_width(int width);

// `out` becomes `view` with a white strip of `strip_width` pixels on its right holding the colour
// bar: out.width = view.width + strip_width, same height. The bar's pixel row y (from its top
// row y0 to its bottom row y1) shows scale_colour at lo + (hi - lo) (y1 - y) / (y1 - y0).
// Throws FormatError for an invalid scale or an empty view.
void compose_with_legend(const RgbImage& view, const Legend& legend, int strip_width, RgbImage& out);

}  // namespace endoproto::render
