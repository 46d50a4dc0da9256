#include "stages/render/overview_legend.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "formats/error.hpp"

namespace endoproto::render {

int legend_strip_width(int width) { return std::clamp(width / 6, 72, 200); }

void compose_with_legend(const RgbImage& view, const Legend& legend, int strip_width, RgbImage& out) {
  validate_colour_scale(legend.scale, "legend");
  if (view.width < 1 || view.height < 1 || strip_width < 1 ||
      view.rgb.size() != 3 * static_cast<std::size_t>(view.width) * static_cast<std::size_t>(view.height))
    fail("legend", "size", "empty view or strip");
  const int W = view.width + strip_width, H = view.height;
  out.width = W;
  out.height = H;
  out.rgb.assign(3 * static_cast<std::size_t>(W) * static_cast<std::size_t>(H), 255);
  // The picture is RGB throughout: OpenCV draws whatever channel order it is given.
  cv::Mat canvas(H, W, CV_8UC3, out.rgb.data());
  const cv::Mat src(view.height, view.width, CV_8UC3, const_cast<std::uint8_t*>(view.rgb.data()));
  src.copyTo(canvas(cv::Rect(0, 0, view.width, view.height)));

  const double font = std::clamp(H / 1000.0, 0.35, 0.8);
  const int thick = font > 0.7 ? 2 : 1;
  const cv::Scalar ink(30, 30, 30);
  const int x0 = view.width + std::max(6, strip_width / 8);
  const int bar_w = std::max(8, strip_width / 5);
  const int y0 = static_cast<int>(0.12 * H), y1 = static_cast<int>(0.88 * H) - 1;
  if (y1 > y0) {
    for (int y = y0; y <= y1; ++y) {
      const double v = legend.scale.lo + (legend.scale.hi - legend.scale.lo) * (y1 - y) / double(y1 - y0);
      const auto c = scale_colour(legend.scale, v);
      cv::line(canvas, {x0, y}, {x0 + bar_w - 1, y}, cv::Scalar(c[0], c[1], c[2]), 1);
    }
    cv::rectangle(canvas, {x0 - 1, y0 - 1}, {x0 + bar_w, y1 + 1}, ink, 1);
    for (int k = 0; k <= 4; ++k) {
      const int y = y1 - static_cast<int>(std::lround((y1 - y0) * k / 4.0));
      const double v = legend.scale.lo + (legend.scale.hi - legend.scale.lo) * k / 4.0;
      char text[32];
      std::snprintf(text, sizeof text, "%.3g", v);
      cv::line(canvas, {x0 + bar_w, y}, {x0 + bar_w + 4, y}, ink, 1);
      int base = 0;
      const cv::Size ts = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, font, thick, &base);
      cv::putText(canvas, text, {x0 + bar_w + 7, y + ts.height / 2}, cv::FONT_HERSHEY_SIMPLEX, font, ink, thick,
                  cv::LINE_AA);
    }
  }
  if (!legend.title.empty()) {
    // Shrunk to fit the strip when needed.
    double f = font;
    int base = 0;
    cv::Size ts = cv::getTextSize(legend.title, cv::FONT_HERSHEY_SIMPLEX, f, thick, &base);
    if (ts.width > strip_width - 8) {
      f *= (strip_width - 8.0) / ts.width;
      ts = cv::getTextSize(legend.title, cv::FONT_HERSHEY_SIMPLEX, f, 1, &base);
    }
    // Clear of the top tick's label, which reaches half a text height above the bar.
    cv::putText(canvas, legend.title, {view.width + 4, std::max(ts.height + 4, y0 - 2 * ts.height)},
                cv::FONT_HERSHEY_SIMPLEX, f, ink, f > 0.7 ? thick : 1, cv::LINE_AA);
  }
  for (const Caption& c : legend.captions) {
    int base = 0;
    cv::getTextSize(c.text, cv::FONT_HERSHEY_SIMPLEX, font, thick, &base);
    cv::putText(canvas, c.text, {c.x + 8, H - 8 - base}, cv::FONT_HERSHEY_SIMPLEX, font, ink, thick, cv::LINE_AA);
  }
}

}  // namespace endoproto::render
