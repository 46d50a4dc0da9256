#include "stages/phantom/phantom_render.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <thread>
#include <vector>

#include "stages/phantom/bias_field.hpp"
#include "stages/phantom/counter_noise.hpp"
#include "stages/common/available_cpus.hpp"

namespace endoproto {

namespace {

// Fraction of the voxel at x inside the wall.
class PartialVolume {
 public:
  PartialVolume(const TubeDistanceField& field, const ImageGeometry& g, const PhantomParams& p)
      : field_(field), sigma_(effective_pv_sigma_mm(p)), n_(p.supersampling) {
    const Eigen::Matrix3d m = g.world_from_index_linear();
    half_diagonal_ = 0.5 * (m.col(0).cwiseAbs() + m.col(1).cwiseAbs() + m.col(2).cwiseAbs()).norm();
    for (int c = 0; c < 3; ++c) step_[c] = m.col(c);
  }

  double operator()(const Eigen::Vector3d& x) const {
    if (field_.surely_far(x)) return 0.0;
    const double d = field_.signed_distance(x);
    if (!std::isfinite(d)) return 0.0;
    if (sigma_ > 0.0) return 0.5 * std::erfc(d / (std::sqrt(2.0) * sigma_));
    // Hard wall: a voxel wholly on one side needs no sub-samples.
    if (d >= half_diagonal_) return 0.0;
    if (d <= -half_diagonal_) return 1.0;
    int inside = 0;
    for (int c = 0; c < n_; ++c)
      for (int b = 0; b < n_; ++b)
        for (int a = 0; a < n_; ++a) {
          const Eigen::Vector3d off((a + 0.5) / n_ - 0.5, (b + 0.5) / n_ - 0.5, (c + 0.5) / n_ - 0.5);
          const Eigen::Vector3d y = x + off.x() * step_[0] + off.y() * step_[1] + off.z() * step_[2];
          if (field_.signed_distance(y) < 0.0) ++inside;
        }
    return double(inside) / double(n_ * n_ * n_);
  }

 private:
  const TubeDistanceField& field_;
  double sigma_;
  int n_;
  double half_diagonal_ = 0.0;
  Eigen::Vector3d step_[3];
};

// uint16 rounds the float32 value, so a uint16 phantom is exactly the float32 one quantised.
template <class T>
void store(T& out, double v) {
  const float f = static_cast<float>(v);
  if constexpr (std::is_same_v<T, float>) {
    out = f;
  } else {
    out = static_cast<T>(std::clamp(std::round(double(f)), 0.0, 65535.0));
  }
}

}  // namespace

Volume render_phantom_volume(const TubeDistanceField& field, const ImageGeometry& g, const PhantomParams& p) {
  Volume vol = make_volume(g, p.pixel_type);
  Eigen::Vector3d lo, hi;
  g.world_bounds(lo, hi);
  const BiasField bias(p.bias_amplitude, p.seed, lo, hi);
  const PartialVolume pv(field, g, p);
  const std::uint64_t key = counter_key(p.seed, 1);
  const double fg = p.lumen, bg = p.background, sigma = p.noise_sigma;
  const bool rician = p.noise_model == NoiseModel::Rician;
  const Eigen::Matrix3d step = g.world_from_index_linear();

  const std::int64_t nz = g.size[2];
  int threads = p.threads > 0 ? p.threads : available_cpus();
  threads = int(std::min<std::int64_t>(threads, nz));
  std::atomic<std::int64_t> next_slice{0};
  std::vector<std::exception_ptr> failures(static_cast<std::size_t>(threads));

  auto work = [&](auto& voxels, int worker) {
    try {
      for (std::int64_t k; (k = next_slice.fetch_add(1)) < nz;) {
        for (std::int64_t j = 0; j < g.size[1]; ++j) {
          const Eigen::Vector3d row = g.origin_mm + double(j) * step.col(1) + double(k) * step.col(2);
          for (std::int64_t i = 0; i < g.size[0]; ++i) {
            const std::int64_t n = g.linear_index(i, j, k);
            const Eigen::Vector3d x = row + double(i) * step.col(0);
            double v = bias.factor(x) * (bg + (fg - bg) * pv(x));
            if (sigma > 0.0) {
              double z0, z1;
              normal_pair(key, std::uint64_t(n), z0, z1);
              v = rician ? std::hypot(v + sigma * z0, sigma * z1) : v + sigma * z0;
            }
            store(voxels[std::size_t(n)], v);
          }
        }
      }
    } catch (...) {
      failures[std::size_t(worker)] = std::current_exception();
      next_slice.store(nz);
    }
  };

  std::visit(
      [&](auto& voxels) {
        using T = typename std::decay_t<decltype(voxels)>::value_type;
        if constexpr (std::is_same_v<T, float> || std::is_same_v<T, std::uint16_t>) {
          std::vector<std::thread> pool;
          for (int t = 1; t < threads; ++t) pool.emplace_back([&, t] { work(voxels, t); });
          work(voxels, 0);
          for (auto& th : pool) th.join();
        }
      },
      vol.voxels);
  for (auto& e : failures)
    if (e) std::rethrow_exception(e);
  return vol;
}

}  // namespace endoproto
