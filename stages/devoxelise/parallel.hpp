// Thread fan-out for the devoxelise kernels (std::thread, no global pool) and the progress
// callback through which the stage reports to its caller. The library never prints: the caller
// decides whether and how to show progress.
#pragma once

#include <cstdint>
#include <functional>
#include <string_view>

namespace endoproto {

// Called with the name of the running step ("segment", "isosurface", ...) and the fraction of it
// done, in [0, 1]; always from the thread that called the stage, never from a worker.
using ProgressFn = std::function<void(std::string_view step, double fraction)>;

// `requested` threads, or the hardware concurrency when requested <= 0; at least 1.
int resolve_threads(int requested);

// Runs body(begin, end) over [0, count) cut into chunks of `grain` items, handed out dynamically
// to `threads` threads of which the caller is one. Results must not depend on which thread ran
// which chunk: bodies write only to places fixed by the item index, which keeps every output
// identical for any thread count. `on_progress` (optional) is called on the caller's thread with
// the fraction of chunks done. The first exception thrown by a body is rethrown on the caller
// once all threads have stopped; the remaining chunks are skipped.
void parallel_for(std::int64_t count, std::int64_t grain, int threads,
                  const std::function<void(std::int64_t begin, std::int64_t end)>& body,
                  const std::function<void(double fraction)>& on_progress = {});

}  // namespace endoproto
