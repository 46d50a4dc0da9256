// libFuzzer harness: points from 3D Slicer markups (.mrk.json): read_points.
// The contract checked on every input is in tests/fuzz/fuzz_targets.hpp.
#include "tests/fuzz/fuzz_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return endoproto::fuzz::fuzz_one("points_mrk", data, size);
}
