// ENDOPROTO_TEST_ASAN is defined when the test is built with AddressSanitizer (gcc's
// __SANITIZE_ADDRESS__ or clang's __has_feature), for checks that do not hold under it
// (timings, the memory map).
#pragma once

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ENDOPROTO_TEST_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) && !defined(ENDOPROTO_TEST_ASAN)
#define ENDOPROTO_TEST_ASAN 1
#endif
