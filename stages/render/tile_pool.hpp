// A small persistent set of threads that share out the tiles of one frame. Frames come at 60 per
// second or more, so threads are started once, and tiles are handed out through one atomic
// counter rather than a lock per tile.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace endoproto::render {

class TilePool {
 public:
  // threads <= 0: one per hardware core. The calling thread works too, so `threads` is the total.
  explicit TilePool(int threads);
  ~TilePool();
  TilePool(const TilePool&) = delete;
  TilePool& operator=(const TilePool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }

  // Calls body(i) for every i in [0, count) and returns when all calls are done. Which thread
  // runs which index varies from run to run, so body must write only to index i's own output.
  // The first exception thrown by a body is rethrown here once every index has been handed out.
  void run(std::size_t count, const std::function<void(std::size_t)>& body);

 private:
  void worker_loop();
  void drain();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(std::size_t)>* body_ = nullptr;
  std::size_t count_ = 0;
  std::atomic<std::size_t> next_{0};
  int active_ = 0;             // workers still inside the current round
  unsigned long round_ = 0;    // bumped for every run(), so a worker never joins a round twice
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace endoproto::render
