#include "stages/centreline/minimal_paths.hpp"

#include <array>
#include <cmath>
#include <limits>

namespace endoproto {

namespace {

// Binary min-heap of voxel ids keyed by cost, with each id's slot recorded so a cost decrease
// moves the entry instead of pushing a duplicate. Entries carry their key (a copy of the cost
// the caller set before queuing), so the sifts read the heap array only.
class IndexedHeap {
 public:
  explicit IndexedHeap(std::size_t n) : slot_(n, -1) {}
  bool empty() const { return heap_.empty(); }

  void push_or_decrease(std::int32_t v, double key) {
    std::int32_t s = slot_[v];
    if (s < 0) {
      s = static_cast<std::int32_t>(heap_.size());
      heap_.push_back({key, v});
    } else {
      heap_[s].key = key;
    }
    sift_up(s);
  }

  std::int32_t pop() {
    const std::int32_t top = heap_.front().id;
    slot_[top] = -2;  // settled: never queued again
    const Entry last = heap_.back();
    heap_.pop_back();
    if (!heap_.empty()) {
      heap_[0] = last;
      sift_down(0);
    }
    return top;
  }

  bool settled(std::int32_t v) const { return slot_[v] == -2; }

 private:
  struct Entry {
    double key;
    std::int32_t id;
  };
  void sift_up(std::int32_t s) {
    const Entry e = heap_[s];
    while (s > 0) {
      const std::int32_t p = (s - 1) / 2;
      if (heap_[p].key <= e.key) break;
      heap_[s] = heap_[p];
      slot_[heap_[s].id] = s;
      s = p;
    }
    heap_[s] = e;
    slot_[e.id] = s;
  }
  void sift_down(std::int32_t s) {
    const std::int32_t n = static_cast<std::int32_t>(heap_.size());
    const Entry e = heap_[s];
    for (;;) {
      std::int32_t c = 2 * s + 1;
      if (c >= n) break;
      if (c + 1 < n && heap_[c + 1].key < heap_[c].key) ++c;
      if (heap_[c].key >= e.key) break;
      heap_[s] = heap_[c];
      slot_[heap_[s].id] = s;
      s = c;
    }
    heap_[s] = e;
    slot_[e.id] = s;
  }

  std::vector<Entry> heap_;
  std::vector<std::int32_t> slot_;  // -1 never queued, -2 settled, else position in heap_
};

}  // namespace

PathField minimal_paths(const LumenVoxels& lumen, const Eigen::Vector3d& spacing_mm,
                        std::int32_t source, const std::vector<float>& weight) {
  const std::size_t n = static_cast<std::size_t>(lumen.count());
  PathField f;
  f.cost.assign(n, std::numeric_limits<double>::infinity());
  f.parent.assign(n, -1);
  if (source < 0 || static_cast<std::size_t>(source) >= n) return f;
  const Neighbourhood nb = make_neighbourhood(lumen.size, spacing_mm);
  const bool unit = weight.empty();
  IndexedHeap heap(n);
  f.cost[source] = 0.0;
  heap.push_or_decrease(source, 0.0);
  while (!heap.empty()) {
    const std::int32_t v = heap.pop();
    const double cv = f.cost[v];
    const double wv = unit ? 1.0 : weight[v];
    for_each_lumen_neighbour(lumen, nb, v, [&](std::int32_t u, int s) {
      if (heap.settled(u)) return;
      const double wu = unit ? 1.0 : weight[u];
      const double c = cv + nb.length_mm[s] * 0.5 * (wv + wu);
      if (c < f.cost[u]) {
        f.cost[u] = c;
        f.parent[u] = v;
        heap.push_or_decrease(u, c);
      }
    });
  }
  return f;
}

PathField geodesic_distances(const LumenVoxels& lumen, const Eigen::Vector3d& spacing_mm, std::int32_t source) {
  const std::size_t n = static_cast<std::size_t>(lumen.count());
  PathField f;
  f.cost.assign(n, std::numeric_limits<double>::infinity());
  f.parent.assign(n, -1);
  if (source < 0 || static_cast<std::size_t>(source) >= n) return f;
  const Neighbourhood nb = make_neighbourhood(lumen.size, spacing_mm);
  const double unit = spacing_mm.minCoeff() / 8.0;
  std::array<std::uint32_t, 26> w;
  std::uint32_t wmax = 1;
  for (int s = 0; s < 26; ++s) {
    w[s] = std::max<std::uint32_t>(1, static_cast<std::uint32_t>(std::lround(nb.length_mm[s] / unit)));
    wmax = std::max(wmax, w[s]);
  }
  // Costs in units; every tentative cost is within wmax of the current minimum, so wmax + 1
  // buckets used circularly hold the whole frontier. A voxel may sit in several buckets (lazy
  // deletion); each voxel is improved at most 26 times, so the buckets hold at most 26 N entries
  // in total over the run, and they are emptied as the run advances.
  std::vector<std::uint32_t> dist(n, std::numeric_limits<std::uint32_t>::max());
  std::vector<std::vector<std::int32_t>> bucket(wmax + 1);
  dist[source] = 0;
  bucket[0].push_back(source);
  std::size_t pending = 1;
  for (std::uint64_t d = 0; pending > 0; ++d) {
    std::vector<std::int32_t>& b = bucket[d % (wmax + 1)];
    while (!b.empty()) {
      const std::int32_t v = b.back();
      b.pop_back();
      --pending;
      if (dist[v] != d) continue;  // stale entry
      for_each_lumen_neighbour(lumen, nb, v, [&](std::int32_t u, int s) {
        const std::uint64_t c = d + w[s];
        if (c < dist[u]) {
          dist[u] = static_cast<std::uint32_t>(c);
          f.parent[u] = v;
          bucket[c % (wmax + 1)].push_back(u);
          ++pending;
        }
      });
    }
  }
  for (std::size_t v = 0; v < n; ++v)
    if (dist[v] != std::numeric_limits<std::uint32_t>::max()) f.cost[v] = dist[v] * unit;
  return f;
}

std::vector<std::int32_t> backtrack(const PathField& field, std::int32_t from) {
  std::vector<std::int32_t> path;
  if (from < 0 || static_cast<std::size_t>(from) >= field.cost.size()) return path;
  if (!(field.cost[from] < std::numeric_limits<double>::infinity())) return path;
  const std::size_t bound = field.cost.size();
  for (std::int32_t v = from; v >= 0 && path.size() <= bound; v = field.parent[v]) path.push_back(v);
  return path;
}

std::vector<float> centring_weight(const LumenVoxels& lumen, double min_spacing_mm) {
  std::vector<float> w(lumen.depth_mm.size());
  const double h = min_spacing_mm;
  for (std::size_t v = 0; v < w.size(); ++v) {
    const double q = h / (static_cast<double>(lumen.depth_mm[v]) + 0.5 * h);
    w[v] = static_cast<float>(q * q);
  }
  return w;
}

}  // namespace endoproto
