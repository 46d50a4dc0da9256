// Draws one slice for a report: the volume's intensities through a grey window, the lumen
// mask's contour (its 0.5 level after trilinear sampling), the centreline projected on the plane
// (faint everywhere, solid where the duct crosses the plane, that is within one radius of it),
// a circle of the centreline radius where the centreline pierces the plane (at more than 30
// degrees to it), the lines where the
// other two planes through the point cut this one, and the patient orientation letters.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/volume.hpp"
#include "stages/report/slice_plane.hpp"

namespace endoproto::report {

struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  // row-major, 3 bytes per pixel
  const std::uint8_t* at(int column, int row) const { return &rgb[3 * (static_cast<std::size_t>(row) * width + column)]; }
};

// Colours of the overlay (RGB), so that tests and the report's legend agree with the drawing.
inline constexpr std::uint8_t kMaskColour[3] = {255, 210, 0};
inline constexpr std::uint8_t kCentrelineColour[3] = {0, 200, 255};
inline constexpr std::uint8_t kCrossingColour[3] = {255, 50, 50};
inline constexpr std::uint8_t kCrosshairColour[3] = {60, 200, 60};
inline constexpr std::uint8_t kOutsideColour[3] = {20, 24, 40};

struct GreyWindow {
  double low = 0.0;   // intensity drawn black
  double high = 1.0;  // intensity drawn white
};

// The window between the `low_percent` and `high_percent` percentiles of the volume's values
// (NaNs skipped); a constant volume gets a window of width 1 around its value.
GreyWindow percentile_window(const Volume& volume, double low_percent = 0.5, double high_percent = 99.5);

struct SliceOverlay {
  const Volume* mask = nullptr;            // lumen mask on any grid (non-zero inside), optional
  const Centreline* centreline = nullptr;  // optional
  Eigen::Vector3d point_mm = Eigen::Vector3d::Zero();  // the point the three planes pass through
  bool labels = true;                      // orientation letters and the plane's title
};

struct SliceStats {
  int centreline_crossings = 0;  // where the centreline pierces the plane at more than 30 degrees
  std::int64_t mask_pixels = 0;  // pixels inside the mask's 0.5 level
  std::int64_t contour_pixels = 0;
};

RgbImage draw_slice(const Volume& volume, const SlicePlane& plane, const GreyWindow& window,
                    const SliceOverlay& overlay, SliceStats* stats = nullptr);

// PNG bytes of `image` (OpenCV's encoder). Throws std::runtime_error when encoding fails.
std::string encode_png(const RgbImage& image);

}  // namespace endoproto::report
