// The number of CPUs this process may run on: its affinity mask (sched_getaffinity), which
// taskset, mpirun's binding and batch schedulers (Slurm's cgroups and cpusets) narrow, rather
// than the machine's core count (std::thread::hardware_concurrency), which would oversubscribe
// the cores a job was given. Every "0 threads: all cores" option resolves through it.
#pragma once

#include <sched.h>

#include <algorithm>
#include <thread>

namespace endoproto {

// At least 1. Falls back on hardware_concurrency when the mask cannot be read.
inline int available_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(0, sizeof set, &set) == 0) {
    const int n = CPU_COUNT(&set);
    if (n > 0) return n;
  }
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

}  // namespace endoproto
