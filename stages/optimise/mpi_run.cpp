#include "stages/optimise/mpi_run.hpp"

#include <gnu/libc-version.h>
#include <mpi.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "stages/optimise/checkpoint_file.hpp"
#include "stages/optimise/ga_bytes.hpp"
#include "stages/optimise/random_stream.hpp"
#include "stages/optimise/worker_pool.hpp"

#ifndef ENDOPROTO_VERSION
#define ENDOPROTO_VERSION "0.0.0"
#endif

namespace endoproto {

namespace {

enum Tag : int { kHello = 1, kVerdict = 2, kTask = 3, kResult = 4, kFailure = 5, kStop = 6 };

// Polls for a message from `source` (MPI_ANY_SOURCE) with sleeps growing to 1 ms: a blocking
// receive busy-waits inside MPI and burns a core the evaluations need.
MPI_Status wait_for_message(int source) {
  int flag = 0;
  MPI_Status status;
  for (int idle = 0;; ++idle) {
    MPI_Iprobe(source, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
    if (flag) return status;
    std::this_thread::sleep_for(std::chrono::microseconds(idle < 20 ? 50 : 1000));
  }
}

std::string receive_bytes(const MPI_Status& status) {
  int count = 0;
  MPI_Get_count(&status, MPI_BYTE, &count);
  std::string bytes(static_cast<std::size_t>(count), '\0');
  MPI_Recv(bytes.data(), count, MPI_BYTE, status.MPI_SOURCE, status.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return bytes;
}

void send_bytes(const std::string& bytes, int dest, int tag) {
  MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD);
}

std::string hex64(std::uint64_t v) {
  char t[17];
  std::snprintf(t, sizeof t, "%016llx", static_cast<unsigned long long>(v));
  return t;
}

// Rank 0's side of a generation: tasks go to the ranks with free threads while this process's
// threads take tasks from the same queue; whoever finishes takes the next.
class MasterEvaluator final : public BatchEvaluator {
 public:
  MasterEvaluator(int size, const std::vector<int>& rank_threads, int threads)
      : size_(size), rank_threads_(rank_threads), threads_(threads), pool_(threads + 1),
        busy_s_(static_cast<std::size_t>(size), 0.0) {}
  // ENDOPROTO_MPI_STATS set: the distribution's own cost, and where the evaluating threads'
  // time went, on stderr (scripts/bench-optimise).
  ~MasterEvaluator() override {
    if (std::getenv("ENDOPROTO_MPI_STATS") == nullptr || remote_ == 0) return;
    std::fprintf(stderr, "MPI: %ld of %ld evaluations on other ranks; %.1f us of rank 0's time each to send, receive and "
                 "decode\n", remote_, remote_ + local_.load(), 1e6 * message_s_ / double(remote_));
    // Each rank's threads could have evaluated for the batches' whole wall time: what they did
    // not is idle, mostly at the generations' ends (the last evaluations of a generation run
    // while the threads that finished wait for the next one).
    double busy = 0.0, capacity = 0.0;
    for (int r = 0; r < size_; ++r) {
      const int t = r == 0 ? threads_ : rank_threads_[static_cast<std::size_t>(r)];
      const double slots = batch_s_ * t;
      busy += busy_s_[static_cast<std::size_t>(r)];
      capacity += slots;
      std::fprintf(stderr, "MPI: rank %d (%d threads) evaluated %.2f s of its %.2f s in the generations (%.0f %%)\n", r, t,
                   busy_s_[static_cast<std::size_t>(r)], slots, slots > 0.0 ? 100.0 * busy_s_[static_cast<std::size_t>(r)] / slots : 0.0);
    }
    std::fprintf(stderr, "MPI: %ld generations took %.2f s, %.2f s of them after their last task was handed out; the "
                 "evaluating threads were idle %.2f s of %.2f s (%.1f %%)\n", batches_, batch_s_, tail_s_,
                 capacity - busy, capacity, capacity > 0.0 ? 100.0 * (capacity - busy) / capacity : 0.0);
  }
  // Workspace 0 belongs to the thread that talks to the ranks; 1..threads evaluate here.
  int workers() const override { return threads_ + 1; }
  int threads() const override { return threads_; }

  void evaluate(EvaluationBatch& batch, const std::function<void(std::size_t, int)>& evaluate_here) override {
    const std::size_t n = batch.slots.size();
    std::atomic<std::size_t> next{0};
    std::atomic<bool> messenger{false};
    const auto t0 = Clock::now();
    std::mutex busy_mutex;
    double local_busy = 0.0;
    pool_.parallel_for(static_cast<std::size_t>(threads_) + 1, [&](std::size_t, int worker) {
      if (!messenger.exchange(true)) {
        dispatch(batch, next);
        return;
      }
      double busy = 0.0;
      for (std::size_t i; (i = next.fetch_add(1)) < n;) {
        const auto e0 = Clock::now();
        evaluate_here(i, worker);
        busy += seconds_since(e0);
        ++local_;
      }
      note_dry(n, next, t0);
      std::lock_guard<std::mutex> lock(busy_mutex);
      local_busy += busy;
    });
    const double wall = seconds_since(t0);
    busy_s_[0] += local_busy;
    batch_s_ += wall;
    tail_s_ += wall - dry_at_s_;
    dry_at_s_ = wall;
    dry_noted_ = false;
    ++batches_;
  }

 private:
  using Clock = std::chrono::steady_clock;
  static double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

  // The first time a thread finds the queue empty: the batch's last task has been handed out.
  void note_dry(std::size_t n, const std::atomic<std::size_t>& next, Clock::time_point t0) {
    if (next.load() < n) return;
    std::lock_guard<std::mutex> lock(dry_mutex_);
    if (!dry_noted_) {
      dry_noted_ = true;
      dry_at_s_ = seconds_since(t0);
    }
  }

  void dispatch(EvaluationBatch& batch, std::atomic<std::size_t>& next) {
    const std::size_t n = batch.slots.size();
    const auto t_batch = Clock::now();
    // A rank holds one task beyond its threads while the queue is longer than all the threads
    // of the run can take: its threads then start the next evaluation as they finish one,
    // instead of waiting for rank 0's answer (a round trip of milliseconds on a loaded machine);
    // near a generation's end each rank holds only what its threads evaluate, so that no task
    // waits on a busy rank while another's threads are free.
    int all_threads = threads_;
    for (int r = 1; r < size_; ++r) all_threads += rank_threads_[static_cast<std::size_t>(r)];
    std::vector<int> held(static_cast<std::size_t>(size_), 0);
    const auto may_take = [&](int r) {
      const int h = held[static_cast<std::size_t>(r)], t = rank_threads_[static_cast<std::size_t>(r)];
      return h < t || (h == t && next.load() + static_cast<std::size_t>(all_threads) < n);
    };
    std::size_t in_flight = 0;
    std::string failure;
    for (;;) {
      for (int r = 1; r < size_ && failure.empty(); ++r) {
        while (may_take(r)) {
          const std::size_t i = next.fetch_add(1);
          if (i >= n) break;
          const auto t0 = Clock::now();
          ByteWriter w;
          w.put<std::uint64_t>(i);
          w.put<std::int64_t>(batch.generation);
          w.put<std::uint64_t>(batch.slots[i]);
          w.put((*batch.individuals)[batch.slots[i]].genome);
          send_bytes(w.bytes(), r, kTask);
          message_s_ += seconds_since(t0);
          ++held[static_cast<std::size_t>(r)];
          ++in_flight;
        }
      }
      note_dry(n, next, t_batch);
      if (in_flight == 0 && (next.load() >= n || !failure.empty())) break;
      if (in_flight == 0) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        continue;
      }
      const MPI_Status status = wait_for_message(MPI_ANY_SOURCE);
      const auto t0 = Clock::now();
      const std::string bytes = receive_bytes(status);
      --in_flight;
      --held[static_cast<std::size_t>(status.MPI_SOURCE)];
      ByteReader r(bytes, "rank " + std::to_string(status.MPI_SOURCE));
      if (status.MPI_TAG == kFailure) {
        if (failure.empty()) failure = "rank " + std::to_string(status.MPI_SOURCE) + ": " + r.get_string("failure");
        next.store(n);  // stop handing out work; evaluations under way finish
        continue;
      }
      const std::size_t i = static_cast<std::size_t>(r.get<std::uint64_t>("task"));
      if (i >= n) throw std::runtime_error("rank " + std::to_string(status.MPI_SOURCE) + ": result for no task");
      busy_s_[static_cast<std::size_t>(status.MPI_SOURCE)] += r.get<double>("seconds");
      (*batch.individuals)[batch.slots[i]].evaluation = r.get_evaluation("evaluation");
      message_s_ += seconds_since(t0);
      ++remote_;
    }
    if (!failure.empty()) throw std::runtime_error(failure);
  }

  int size_;
  std::vector<int> rank_threads_;
  int threads_;
  WorkerPool pool_;
  long remote_ = 0;
  std::atomic<long> local_{0};
  double message_s_ = 0.0;
  // The evaluating threads' time, for ENDOPROTO_MPI_STATS: per rank, the seconds its threads
  // evaluated; the batches' wall time; and the time from a batch's last hand-out to its end.
  std::vector<double> busy_s_;
  double batch_s_ = 0.0, tail_s_ = 0.0, dry_at_s_ = 0.0;
  long batches_ = 0;
  std::mutex dry_mutex_;
  bool dry_noted_ = false;
};

}  // namespace

std::string mpi_fingerprint() {
  // volatile: computed by this process's libm at run time, not folded by the compiler.
  static volatile double args[] = {0.7, 1e6 + 0.1, 1.1, 33.3, 3.7, -2.5, 0.1234567, 700.5};
  std::uint64_t h = 1469598103934665603ull;
  const auto mix = [&](double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    for (int b = 0; b < 8; ++b) {
      h ^= (bits >> (8 * b)) & 0xff;
      h *= 1099511628211ull;
    }
  };
  for (int k = 0; k < 64; ++k) {
    const double x = args[k % 8] * (1.0 + k * 1e-3), y = args[(k + 3) % 8];
    mix(std::exp(x * 1e-2));
    mix(std::sin(x));
    mix(std::cos(x));
    mix(std::pow(std::abs(x), y * 1e-1));
    mix(std::log(std::abs(x) + 1.0));
    mix(std::atan2(x, y));
    mix(std::tanh(x * 1e-3));
  }
  std::string f = std::string("build endoproto ") + ENDOPROTO_VERSION + " " + __VERSION__ + " " +
                  file_digest("/proc/self/exe") + "; libc " + gnu_get_libc_version() + "; libm " + hex64(h);
  if (const char* salt = std::getenv("ENDOPROTO_FINGERPRINT_SALT")) f += std::string("; salt ") + salt;
  return f;
}

MpiRun::MpiRun() {
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  if (provided < MPI_THREAD_SERIALIZED) {
    MPI_Finalize();
    throw std::runtime_error("MPI: the library gives no serialized threads (MPI_THREAD_SERIALIZED)");
  }
}

MpiRun::~MpiRun() {
  if (rank_ == 0 && !stopped_) {
    ByteWriter w;
    w.put<std::int32_t>(exit_code_);
    for (int r = 1; r < size_; ++r) send_bytes(w.bytes(), r, kStop);
  }
  MPI_Finalize();
}

bool MpiRun::handshake(const std::string& run_key, int threads) {
  const std::string mine = mpi_fingerprint();
  if (rank_ != 0) {
    ByteWriter w;
    w.put_string(mine);
    w.put_string(run_key);
    w.put<std::int32_t>(threads);
    send_bytes(w.bytes(), 0, kHello);
    const MPI_Status status = wait_for_message(0);
    const std::string verdict = receive_bytes(status);
    if (status.MPI_TAG == kStop) stopped_ = true;  // rank 0 failed before the run
    return status.MPI_TAG == kVerdict && !verdict.empty() && verdict[0] == 1;
  }
  rank_threads_.assign(static_cast<std::size_t>(size_), 0);
  std::string refusal;
  for (int k = 1; k < size_; ++k) {
    MPI_Status status;
    int flag = 0;
    do {
      MPI_Iprobe(MPI_ANY_SOURCE, kHello, MPI_COMM_WORLD, &flag, &status);
      if (!flag) std::this_thread::sleep_for(std::chrono::microseconds(500));
    } while (!flag);
    const std::string bytes = receive_bytes(status);
    ByteReader r(bytes, "rank " + std::to_string(status.MPI_SOURCE));
    const std::string theirs = r.get_string("fingerprint"), key = r.get_string("run");
    rank_threads_[static_cast<std::size_t>(status.MPI_SOURCE)] = std::max(1, r.get<std::int32_t>("threads"));
    if (!refusal.empty()) continue;
    if (theirs != mine)
      refusal = "MPI: rank " + std::to_string(status.MPI_SOURCE) + " runs another build or libm (" + theirs +
                ") than rank 0 (" + mine + "): results would differ; run the same build on matching nodes";
    else if (key != run_key)
      refusal = "MPI: rank " + std::to_string(status.MPI_SOURCE) +
                " has other settings or input files than rank 0: give every rank the same command line and files";
  }
  const char verdict = refusal.empty() ? 1 : 0;
  for (int k = 1; k < size_; ++k) MPI_Send(&verdict, 1, MPI_BYTE, k, kVerdict, MPI_COMM_WORLD);
  if (!refusal.empty()) {
    stopped_ = true;  // the workers stop on the verdict
    throw std::runtime_error(refusal);
  }
  return true;
}

std::unique_ptr<BatchEvaluator> MpiRun::master_evaluator(int threads) {
  return std::make_unique<MasterEvaluator>(size_, rank_threads_, threads);
}

int MpiRun::serve(Objective& objective, const GaSettings& settings, int threads) {
  objective.prepare_workers(threads);
  struct Task {
    std::uint64_t id;
    std::int64_t generation;
    std::uint64_t slot;
    Genome genome;
  };
  std::mutex mutex;
  std::condition_variable wake;
  std::deque<Task> inbox;
  std::deque<std::pair<int, std::string>> outbox;  // (tag, bytes)
  bool stop = false;
  std::vector<std::thread> evaluators;
  for (int w = 0; w < threads; ++w)
    evaluators.emplace_back([&, w] {
      for (;;) {
        Task t;
        {
          std::unique_lock<std::mutex> lock(mutex);
          wake.wait(lock, [&] { return stop || !inbox.empty(); });
          if (inbox.empty()) return;
          t = std::move(inbox.front());
          inbox.pop_front();
        }
        ByteWriter out;
        int tag = kResult;
        try {
          const auto t0 = std::chrono::steady_clock::now();
          const Evaluation e = evaluate_unit_slot(objective, t.genome, settings.seed, t.generation, t.slot, w);
          out.put<std::uint64_t>(t.id);
          // Its wall time, for rank 0's figures of where the time went (not part of the result).
          out.put<double>(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
          out.put(e);
        } catch (const std::exception& e) {
          tag = kFailure;
          out.put_string(e.what());
        }
        std::lock_guard<std::mutex> lock(mutex);
        outbox.emplace_back(tag, out.take());
      }
    });
  int code = 1;
  for (int idle = 0;; ++idle) {
    {
      std::deque<std::pair<int, std::string>> ready;
      {
        std::lock_guard<std::mutex> lock(mutex);
        ready.swap(outbox);
      }
      for (const auto& [tag, bytes] : ready) send_bytes(bytes, 0, tag);
      if (!ready.empty()) idle = 0;
    }
    int flag = 0;
    MPI_Status status;
    MPI_Iprobe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
    if (!flag) {
      std::this_thread::sleep_for(std::chrono::microseconds(idle < 20 ? 50 : 1000));
      continue;
    }
    idle = 0;
    const std::string bytes = receive_bytes(status);
    ByteReader r(bytes, "rank 0");
    if (status.MPI_TAG == kStop) {
      code = r.get<std::int32_t>("stop");
      break;
    }
    Task t;
    t.id = r.get<std::uint64_t>("task");
    t.generation = r.get<std::int64_t>("generation");
    t.slot = r.get<std::uint64_t>("slot");
    t.genome = r.get_genome("genome");
    {
      std::lock_guard<std::mutex> lock(mutex);
      inbox.push_back(std::move(t));
    }
    wake.notify_one();
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    stop = true;
    inbox.clear();
  }
  wake.notify_all();
  for (std::thread& t : evaluators) t.join();
  stopped_ = true;
  return code;
}

}  // namespace endoproto
