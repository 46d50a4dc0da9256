// A build without MPI: one process only. A launch by mpirun or srun is refused rather than run
// as several independent copies of the same search.
#include <cstdlib>
#include <stdexcept>

#include "stages/optimise/mpi_run.hpp"

namespace endoproto {

std::string mpi_fingerprint() { return "no MPI"; }

MpiRun::MpiRun() {
  throw std::runtime_error("MPI: this endoproto-optimise was built without MPI (install libopenmpi-dev and rebuild)");
}
MpiRun::~MpiRun() = default;
bool MpiRun::handshake(const std::string&, int) { return true; }
std::unique_ptr<BatchEvaluator> MpiRun::master_evaluator(int) { return nullptr; }
int MpiRun::serve(Objective&, const GaSettings&, int) { return 1; }

}  // namespace endoproto
