// libFuzzer harness: ChainDesign JSON: read_chain_design, then the to_json_text round trip.
// The contract checked on every input is in tests/fuzz/fuzz_targets.hpp.
#include "tests/fuzz/fuzz_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return endoproto::fuzz::fuzz_one("chain_design", data, size);
}
