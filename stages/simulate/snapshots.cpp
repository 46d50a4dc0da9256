#include "stages/simulate/snapshots.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/png_encode.hpp"

namespace endoproto::sim {

namespace {

// Yellow (just touching) to red (the run's largest force), BGR.
cv::Scalar force_colour(double f, double f_max) {
  if (!(f > 0.0) || !(f_max > 0.0)) return cv::Scalar(150, 120, 90);
  const double x = std::clamp(f / f_max, 0.0, 1.0);
  return cv::Scalar(0, 230.0 * (1.0 - x), 255);
}

}  // namespace

int write_snapshots(const std::filesystem::path& dir, const ChainTrajectory& t,
                    const std::vector<Eigen::Vector3d>& pts, const Centreline* duct,
                    const SnapshotOptions& o) {
  const std::size_t n = t.samples(), N = static_cast<std::size_t>(t.links), per = N + 1;
  if (n == 0 || pts.size() != n * per) fail(dir.string(), "frames", "no samples to draw");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) fail(dir.string(), "frames", "cannot create the folder: " + ec.message());

  // View plane: the two principal axes of the duct's points (or of the chain's).
  std::vector<Eigen::Vector3d> cloud;
  if (duct)
    for (const auto& b : duct->branches)
      for (const auto& p : b.points) cloud.push_back(p.position_mm);
  if (cloud.size() < 3) cloud = pts;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : cloud) mean += p;
  mean /= static_cast<double>(cloud.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : cloud) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Eigen::Vector3d e1 = es.eigenvectors().col(2), e2 = es.eigenvectors().col(1);
  if (!(es.eigenvalues()(1) > 1e-12 * std::max(1.0, es.eigenvalues()(2)))) {
    // A straight chain or duct: any plane through its axis.
    const Eigen::Vector3d h = std::abs(e1.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    e2 = (h - h.dot(e1) * e1).normalized();
  }
  auto proj = [&](const Eigen::Vector3d& p) { return Eigen::Vector2d((p - mean).dot(e1), (p - mean).dot(e2)); };

  // Wall outline: the centreline offset by its radius across its projected tangent.
  std::vector<std::vector<Eigen::Vector2d>> centre, wall_a, wall_b;
  if (duct)
    for (const auto& b : duct->branches) {
      std::vector<Eigen::Vector2d> c, wa, wb;
      for (const auto& p : b.points) {
        const Eigen::Vector2d q = proj(p.position_mm);
        Eigen::Vector2d tg(p.tangent.dot(e1), p.tangent.dot(e2));
        const Eigen::Vector2d nrm = tg.norm() > 1e-9 ? Eigen::Vector2d(-tg.y(), tg.x()) / tg.norm() : Eigen::Vector2d(0, 0);
        c.push_back(q);
        wa.push_back(q + p.radius_mm * nrm);
        wb.push_back(q - p.radius_mm * nrm);
      }
      centre.push_back(c);
      wall_a.push_back(wa);
      wall_b.push_back(wb);
    }

  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  auto grow = [&](const Eigen::Vector2d& q) { lo = lo.cwiseMin(q); hi = hi.cwiseMax(q); };
  for (const auto& p : pts) grow(proj(p));
  for (const auto* set : {&wall_a, &wall_b})
    for (const auto& l : *set)
      for (const auto& q : l) grow(q);
  const int W = o.width_px, H = o.height_px, margin = 40;
  const Eigen::Vector2d span = (hi - lo).cwiseMax(Eigen::Vector2d(1.0, 1.0));
  const double scale = std::min((W - 2.0 * margin) / span.x(), (H - 2.0 * margin - 30) / span.y());
  const Eigen::Vector2d mid = 0.5 * (lo + hi);
  auto pix = [&](const Eigen::Vector2d& q) {
    return cv::Point(static_cast<int>(std::lround(W / 2.0 + scale * (q.x() - mid.x()))),
                     static_cast<int>(std::lround((H + 30) / 2.0 - scale * (q.y() - mid.y()))));
  };
  auto polyline = [&](cv::Mat& img, const std::vector<Eigen::Vector2d>& l, const cv::Scalar& c, int th) {
    std::vector<cv::Point> p;
    for (const auto& q : l) p.push_back(pix(q));
    if (p.size() >= 2) cv::polylines(img, p, false, c, th, cv::LINE_AA);
  };

  double f_max = 0.0;
  for (double f : t.contact_force_N) f_max = std::max(f_max, f);
  const int thick = std::max(2, static_cast<int>(std::lround(2.0 * o.link_radius_mm * scale)));

  std::vector<std::size_t> which;
  const std::size_t frames = std::min<std::size_t>(n, static_cast<std::size_t>(std::max(1, o.max_frames)));
  for (std::size_t k = 0; k < frames; ++k)
    which.push_back(frames == 1 ? n - 1 : (k * (n - 1)) / (frames - 1));

  int written = 0;
  cv::Mat img(H, W, CV_8UC3), rgb(H, W, CV_8UC3);  // reused: one allocation per run, not per frame
  for (std::size_t k = 0; k < which.size(); ++k) {
    const std::size_t s = which[k];
    img.setTo(cv::Scalar(255, 255, 255));
    for (const auto& l : centre) polyline(img, l, cv::Scalar(215, 215, 215), 1);
    for (const auto* set : {&wall_a, &wall_b})
      for (const auto& l : *set) polyline(img, l, cv::Scalar(90, 90, 90), 2);
    double f_now = 0.0;
    for (std::size_t j = 0; j < N; ++j) {
      const double f = t.contact_force_N[s * N + j];
      f_now = std::max(f_now, f);
      cv::line(img, pix(proj(pts[s * per + j])), pix(proj(pts[s * per + j + 1])), force_colour(f, f_max), thick,
               cv::LINE_AA);
    }
    for (std::size_t j = 0; j <= N; ++j) cv::circle(img, pix(proj(pts[s * per + j])), 2, cv::Scalar(40, 40, 40), -1);
    char text[160];
    std::snprintf(text, sizeof text, "t = %.3f s   insertion %.1f mm   largest link force %.4f N (run: %.4f N)",
                  t.time_s[s], t.insertion_mm[s], f_now, f_max);
    cv::putText(img, text, cv::Point(12, 24), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB);
    // Fast: a frame is mostly flat background, and a run writes many of them.
    const std::string png = encode_png(rgb.data, rgb.cols, rgb.rows, 3, rgb.step, /*fast=*/true);
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04zu.png", k);
    write_file_atomic(dir / name, png);
    ++written;
  }
  return written;
}

}  // namespace endoproto::sim
