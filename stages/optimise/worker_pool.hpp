// A fixed set of worker threads that run index loops: the GA evaluates a generation with one
// parallel_for, reusing the same threads for every generation (starting threads per generation
// would cost more than a level-1 evaluation).
#pragma once

#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace endoproto {

class WorkerPool {
 public:
  // threads <= 0: one per CPU the process may run on (available_cpus). The calling thread works
  // too, so `threads` is the total.
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }

  // Calls body(i, worker) for every i in [0, count), worker in [0, size()), and returns when all
  // calls are done. Indices are handed out dynamically, so the assignment of indices to workers
  // varies between runs: body must write only to its own index's slot. The first exception thrown
  // by a body is rethrown here after the loop has drained.
  void parallel_for(std::size_t count, const std::function<void(std::size_t, int)>& body);

 private:
  void work(int worker);
  void drain(int worker);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(std::size_t, int)>* body_ = nullptr;
  std::size_t count_ = 0, next_ = 0;
  int busy_ = 0;
  unsigned long round_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace endoproto
