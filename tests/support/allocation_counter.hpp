// Heap allocations made through the global operator new since the program started, for tests
// that assert a hot loop allocates nothing. The counting operator new lives in
// allocation_counter.cpp, compiled into the tests that use it (tests/CMakeLists.txt).
#pragma once

namespace endoproto::testing {

long allocation_count();

}  // namespace endoproto::testing
