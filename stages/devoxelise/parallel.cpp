#include "stages/devoxelise/parallel.hpp"
#include "stages/common/available_cpus.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace endoproto {

int resolve_threads(int requested) {
  if (requested > 0) return requested;
  return available_cpus();
}

void parallel_for(std::int64_t count, std::int64_t grain, int threads,
                  const std::function<void(std::int64_t, std::int64_t)>& body,
                  const std::function<void(double)>& on_progress) {
  if (count <= 0) return;
  grain = std::max<std::int64_t>(1, grain);
  const std::int64_t chunks = (count + grain - 1) / grain;
  const int workers = static_cast<int>(std::min<std::int64_t>(std::max(1, threads), chunks));

  std::atomic<std::int64_t> next{0};
  std::atomic<std::int64_t> done{0};
  std::atomic<bool> failed{false};
  std::exception_ptr first_error;
  std::mutex error_mutex;

  auto run = [&](bool report) {
    for (;;) {
      if (failed.load(std::memory_order_relaxed)) return;
      const std::int64_t c = next.fetch_add(1, std::memory_order_relaxed);
      if (c >= chunks) return;
      const std::int64_t begin = c * grain;
      const std::int64_t end = std::min(count, begin + grain);
      try {
        body(begin, end);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!first_error) first_error = std::current_exception();
        failed.store(true);
        return;
      }
      const std::int64_t d = done.fetch_add(1, std::memory_order_relaxed) + 1;
      if (report && on_progress) on_progress(static_cast<double>(d) / static_cast<double>(chunks));
    }
  };

  std::vector<std::thread> pool;
  pool.reserve(static_cast<size_t>(workers - 1));
  for (int t = 1; t < workers; ++t) {
    // Without a new thread the remaining workers simply take more chunks.
    try { pool.emplace_back(run, false); } catch (const std::system_error&) { break; }
  }
  run(true);
  for (auto& th : pool) th.join();
  if (first_error) std::rethrow_exception(first_error);
}

}  // namespace endoproto
