// libFuzzer harness: the navigation session's client messages (stages/navigate/messages.hpp).
// The contract checked on every input is in tests/fuzz/client_message_contract.hpp.
#include <cstdio>

#include "tests/fuzz/client_message_contract.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    endoproto::fuzz::check_client_message(std::string_view(reinterpret_cast<const char*>(data), size));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz target client_message: %s\n", e.what());
    std::fflush(stderr);
    __builtin_trap();
  }
  return 0;
}
