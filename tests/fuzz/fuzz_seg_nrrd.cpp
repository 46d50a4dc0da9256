// libFuzzer harness: 3D Slicer segmentation (.seg.nrrd): read_slicer_segmentation.
// The contract checked on every input is in tests/fuzz/fuzz_targets.hpp.
#include "tests/fuzz/fuzz_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return endoproto::fuzz::fuzz_one("seg_nrrd", data, size);
}
