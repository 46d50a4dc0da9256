#include "stages/report/slice_overlay.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace endoproto::report {

namespace {

// OpenCV draws in BGR.
cv::Scalar bgr(const std::uint8_t c[3]) { return cv::Scalar(c[2], c[1], c[0]); }


// cv drawing takes integer points; a shift of 4 bits keeps a sixteenth of a pixel.
constexpr int kShift = 4;

constexpr double kMinCrossingSine = 0.5;  // sin 30 degrees
cv::Point fixed(const Eigen::Vector2d& p) {
  return {static_cast<int>(std::lround(p.x() * (1 << kShift))), static_cast<int>(std::lround(p.y() * (1 << kShift)))};
}

struct Letters {
  const char *left, *right, *top, *bottom;
};

Letters orientation_letters(PlaneKind k) {
  switch (k) {
    case PlaneKind::Axial: return {"R", "L", "A", "P"};
    case PlaneKind::Coronal: return {"R", "L", "S", "I"};
    case PlaneKind::Sagittal: return {"A", "P", "S", "I"};
  }
  return {"", "", "", ""};
}

void put_text(cv::Mat& img, const std::string& text, cv::Point at, double scale) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

}  // namespace

GreyWindow percentile_window(const Volume& volume, double low_percent, double high_percent) {
  std::vector<float> v = volume.to_float32();
  v.erase(std::remove_if(v.begin(), v.end(), [](float x) { return std::isnan(x); }), v.end());
  if (v.empty()) return {0.0, 1.0};
  auto at = [&](double pct) {
    const std::size_t k = static_cast<std::size_t>(std::clamp(pct / 100.0, 0.0, 1.0) * (v.size() - 1) + 0.5);
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return static_cast<double>(v[k]);
  };
  GreyWindow w{at(low_percent), at(high_percent)};
  if (!(w.high > w.low)) w = {w.low - 0.5, w.low + 0.5};
  return w;
}

RgbImage draw_slice(const Volume& volume, const SlicePlane& plane, const GreyWindow& window,
                    const SliceOverlay& overlay, SliceStats* stats) {
  SliceStats st;
  const std::vector<float> values = sample_slice(volume, plane);
  cv::Mat img(plane.height, plane.width, CV_8UC3);
  const double scale = 255.0 / (window.high - window.low);
  for (int r = 0; r < plane.height; ++r)
    for (int c = 0; c < plane.width; ++c) {
      const float v = values[static_cast<std::size_t>(r) * plane.width + c];
      cv::Vec3b& px = img.at<cv::Vec3b>(r, c);
      if (std::isnan(v)) {
        px = cv::Vec3b(kOutsideColour[2], kOutsideColour[1], kOutsideColour[0]);
      } else {
        const auto g = static_cast<std::uint8_t>(std::clamp((v - window.low) * scale, 0.0, 255.0) + 0.5);
        px = cv::Vec3b(g, g, g);
      }
    }
  const int thick = plane.width > 700 || plane.height > 700 ? 2 : 1;

  // The other two planes through the point.
  const Eigen::Vector2d p = plane.pixel_from_world(overlay.point_mm);
  {
    cv::Mat lines = img.clone();
    cv::line(lines, fixed({p.x(), 0.0}), fixed({p.x(), plane.height - 1.0}), bgr(kCrosshairColour), 1, cv::LINE_AA, kShift);
    cv::line(lines, fixed({0.0, p.y()}), fixed({plane.width - 1.0, p.y()}), bgr(kCrosshairColour), 1, cv::LINE_AA, kShift);
    cv::addWeighted(lines, 0.6, img, 0.4, 0.0, img);
  }

  if (overlay.mask != nullptr) {
    const std::vector<float> m = sample_slice(*overlay.mask, plane);
    cv::Mat inside(plane.height, plane.width, CV_8U);
    for (int r = 0; r < plane.height; ++r)
      for (int c = 0; c < plane.width; ++c) {
        const float v = m[static_cast<std::size_t>(r) * plane.width + c];
        const bool in = !std::isnan(v) && v >= 0.5f;
        inside.at<std::uint8_t>(r, c) = in ? 255 : 0;
        st.mask_pixels += in;
      }
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(inside, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
    // Where the lumen runs out of the image, its region ends on the image border: that is no
    // wall, so contour pixels on the border are left out and a contour is drawn in runs.
    auto on_border = [&](const cv::Point& q) {
      return q.x == 0 || q.y == 0 || q.x == plane.width - 1 || q.y == plane.height - 1;
    };
    for (const auto& k : contours) {
      std::size_t first_border = k.size();
      for (std::size_t i = 0; i < k.size() && first_border == k.size(); ++i)
        if (on_border(k[i])) first_border = i;
      if (first_border == k.size()) {
        cv::polylines(img, k, true, bgr(kMaskColour), thick, cv::LINE_8);
        st.contour_pixels += static_cast<std::int64_t>(k.size());
        continue;
      }
      std::vector<cv::Point> run;
      for (std::size_t n = 1; n <= k.size(); ++n) {
        const cv::Point& q = k[(first_border + n) % k.size()];
        if (!on_border(q)) {
          run.push_back(q);
          ++st.contour_pixels;
          continue;
        }
        if (!run.empty()) cv::polylines(img, run, false, bgr(kMaskColour), thick, cv::LINE_8);
        run.clear();
      }
    }
  }

  if (overlay.centreline != nullptr) {
    cv::Mat faint = img.clone();
    for (const auto& b : overlay.centreline->branches) {
      std::vector<cv::Point> all;
      for (const auto& q : b.points) all.push_back(fixed(plane.pixel_from_world(q.position_mm)));
      cv::polylines(faint, all, false, bgr(kCentrelineColour), 1, cv::LINE_AA, kShift);
    }
    cv::addWeighted(faint, 0.5, img, 0.5, 0.0, img);
    for (const auto& b : overlay.centreline->branches)
      for (std::size_t i = 1; i < b.points.size(); ++i) {
        const auto &a = b.points[i - 1], &c = b.points[i];
        if (std::abs(plane.offset_mm(a.position_mm)) <= a.radius_mm && std::abs(plane.offset_mm(c.position_mm)) <= c.radius_mm)
          cv::line(img, fixed(plane.pixel_from_world(a.position_mm)), fixed(plane.pixel_from_world(c.position_mm)),
                   bgr(kCentrelineColour), thick + 1, cv::LINE_AA, kShift);
      }
    // Crossings last, over the lines. A crossing is counted once: the segment's start on one side
    // (or on the plane), its end strictly on the other.
    for (const auto& b : overlay.centreline->branches)
      for (std::size_t i = 1; i < b.points.size(); ++i) {
        const auto &a = b.points[i - 1], &c = b.points[i];
        const double da = plane.offset_mm(a.position_mm), dc = plane.offset_mm(c.position_mm);
        if (!((da <= 0.0 && dc > 0.0) || (da >= 0.0 && dc < 0.0))) continue;
        // A centreline running within 30 degrees of the plane wanders across it by noise and cuts
        // the duct lengthwise, where a radius circle means nothing.
        const Eigen::Vector3d along = c.position_mm - a.position_mm;
        if (std::abs(along.dot(plane.normal)) < kMinCrossingSine * along.norm()) continue;
        const double t = da / (da - dc);
        const Eigen::Vector3d x = a.position_mm + t * (c.position_mm - a.position_mm);
        const double radius = a.radius_mm + t * (c.radius_mm - a.radius_mm);
        const Eigen::Vector2d px = plane.pixel_from_world(x);
        cv::circle(img, fixed(px), static_cast<int>(std::lround(radius / plane.pixel_mm * (1 << kShift))),
                   bgr(kCrossingColour), thick, cv::LINE_AA, kShift);
        cv::circle(img, fixed(px), 2 << kShift, bgr(kCrossingColour), cv::FILLED, cv::LINE_AA, kShift);
        ++st.centreline_crossings;
      }
  }

  if (overlay.labels) {
    const double ts = std::clamp(std::min(plane.width, plane.height) / 500.0, 0.35, 0.8);
    const Letters l = orientation_letters(plane.kind);
    const int pad = 4, h = static_cast<int>(22 * ts) + 2;
    put_text(img, l.left, {pad, plane.height / 2}, ts);
    put_text(img, l.right, {plane.width - pad - static_cast<int>(14 * ts) - 2, plane.height / 2}, ts);
    put_text(img, l.top, {plane.width / 2, 2 * h + pad}, ts);
    put_text(img, l.bottom, {plane.width / 2, plane.height - pad}, ts);
    const int axis = plane.kind == PlaneKind::Axial ? 2 : plane.kind == PlaneKind::Coronal ? 1 : 0;
    char title[96];
    std::snprintf(title, sizeof title, "%s %c = %.1f mm", plane_name(plane.kind), "xyz"[axis], std::abs(overlay.point_mm[axis]) < 0.05 ? 0.0 : overlay.point_mm[axis]);
    put_text(img, title, {pad, h}, ts);
    // A 10 mm scale bar, bottom left.
    const int bar = static_cast<int>(std::lround(10.0 / plane.pixel_mm));
    if (bar < plane.width / 2) {
      const int y = plane.height - pad - 2;
      cv::line(img, {pad, y}, {pad + bar, y}, cv::Scalar(255, 255, 255), 2, cv::LINE_8);
      put_text(img, "10 mm", {pad, y - 6}, ts * 0.8);
    }
  }

  RgbImage out;
  out.width = plane.width;
  out.height = plane.height;
  out.rgb.resize(static_cast<std::size_t>(3) * plane.width * plane.height);
  cv::Mat rgb(plane.height, plane.width, CV_8UC3, out.rgb.data());
  cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB);
  if (stats != nullptr) *stats = st;
  return out;
}

std::string encode_png(const RgbImage& image) {
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat bgr_image;
  cv::cvtColor(rgb, bgr_image, cv::COLOR_RGB2BGR);
  std::vector<uchar> bytes;
  if (!cv::imencode(".png", bgr_image, bytes)) throw std::runtime_error("PNG encoding failed");
  return std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

}  // namespace endoproto::report
