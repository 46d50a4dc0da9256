// endoproto-optimise over MPI processes (mpirun, srun): rank 0 runs the genetic algorithm and
// hands each generation's evaluations to the ranks one at a time as they free up (master-worker,
// dynamic balance: a rank with T threads holds up to T evaluations, T + 1 while the queue is
// longer than all the run's threads take); its own threads evaluate from the same queue. Every rank builds the same objective from the same command line; an
// evaluation travels as raw bytes (stages/optimise/ga_bytes.hpp): the task is (generation, slot,
// genome), the result the Evaluation, every bit of it. Each result depends only on the genome and
// its stream (seed, generation, slot), so a run gives the same bytes for any ranks x threads and
// any order of completion, and equals --threads 1.
//
// MPI is initialised only when a launcher's environment is present (mpi_launched): a plain run
// never calls MPI_Init (about 0.4 s). Only one thread calls MPI at a time (MPI_THREAD_SERIALIZED);
// a waiting rank polls (MPI_Iprobe) with sleeps of at most 1 ms instead of a blocking receive,
// which would spin a core.
//
// At start every rank sends rank 0 its fingerprint (mpi_fingerprint: the build, the C library,
// the results' bits of a fixed set of libm calls, which differ where glibc takes another code
// path on another CPU) and its run key (the settings and the digests of its input files): rank 0
// refuses a mismatch with one line naming the rank and what differs, and every rank exits 1.
// ENDOPROTO_FINGERPRINT_SALT, when set, is appended to the fingerprint: the tests perturb one
// rank's with it. A rank that dies ends the job through the launcher (MPI's errors are fatal):
// non-zero exit, and no output, since outputs are written only at the end, by rank 0.
#pragma once

#include <memory>
#include <string>

#include "stages/optimise/genetic_algorithm.hpp"

namespace endoproto {

// True when the environment is a launcher's: OMPI_COMM_WORLD_SIZE, PMI_SIZE, PMIX_RANK, or
// SLURM_PROCID with SLURM_NTASKS > 1 (a plain srun of one task stays a plain run).
bool mpi_launched();

// The fingerprint text: "build ...; libc ...; libm ...[; salt ...]".
std::string mpi_fingerprint();

class MpiRun {
 public:
  // Initialises MPI (the caller checked mpi_launched). Throws std::runtime_error when MPI cannot
  // give serialized threads.
  MpiRun();
  // Tells the workers to stop (with exit code 1 when the run failed) and finalises MPI.
  ~MpiRun();
  MpiRun(const MpiRun&) = delete;
  MpiRun& operator=(const MpiRun&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }

  // Exchanges fingerprints and run keys: on rank 0 throws std::runtime_error (one line) for a
  // rank whose differ; on another rank returns false when rank 0 refused (the caller exits 1).
  bool handshake(const std::string& run_key, int threads);

  // Rank 0: the evaluator the genetic algorithm hands its batches to; `threads` evaluate here.
  std::unique_ptr<BatchEvaluator> master_evaluator(int threads);

  // Other ranks: evaluates what rank 0 sends, on `threads` threads, until it says stop; returns
  // the exit code rank 0 gives (0 after a successful run).
  int serve(Objective& objective, const GaSettings& settings, int threads);

  // Rank 0, at the end: 0 for a run that succeeded (the workers then exit 0).
  void finish(int exit_code) { exit_code_ = exit_code; }

 private:
  int rank_ = 0, size_ = 1;
  int exit_code_ = 1;
  std::vector<int> rank_threads_;  // rank 0: each rank's evaluation threads
  bool stopped_ = false;
};

}  // namespace endoproto
