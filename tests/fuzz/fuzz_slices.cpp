// libFuzzer harness: a slice stack of one PNG (input starting with the PNG signature) or TIFF slice: read_slice_stack.
// The contract checked on every input is in tests/fuzz/fuzz_targets.hpp.
#include "tests/fuzz/fuzz_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return endoproto::fuzz::fuzz_one("slices", data, size);
}
