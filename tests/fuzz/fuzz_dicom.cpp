// libFuzzer harness: a DICOM series of one file: read_dicom_series, GDCM survival check in a
// forked child included.
// The contract checked on every input is in tests/fuzz/fuzz_targets.hpp.
//
// The reader puts every file through GDCM in a forked child first, because Debian's GDCM aborts
// on some corrupt files. That child inherits libFuzzer's and ASan's crash handlers, which would
// report an abort inside GDCM (not our code, and one the reader handles) as a crash of the
// harness. So the child gets the default handlers back, as it has in a plain program, and dies
// by the signal the reader expects. Errors the sanitizers find in our own code in the child are
// still reported: those come from the instrumentation, not from a signal.
#include <pthread.h>
#include <signal.h>

#include "tests/fuzz/fuzz_targets.hpp"

namespace {

void default_crash_signals_in_child() {
  for (const int sig : {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL}) ::signal(sig, SIG_DFL);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  ::pthread_atfork(nullptr, nullptr, default_crash_signals_in_child);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return endoproto::fuzz::fuzz_one("dicom", data, size);
}
