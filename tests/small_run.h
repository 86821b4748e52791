// Smaller runs of the slowest tests under the sanitizers (#16).
#pragma once

#include <cstdlib>
#include <cstring>

namespace mvg::test {

// True when the environment sets MVG_TEST_SMALL (`make test-asan` does): a
// test far too slow under AddressSanitizer then runs fewer trials or smaller
// inputs through SmallOr, never none.
inline bool SmallRun() {
  const char* value = std::getenv("MVG_TEST_SMALL");
  return value != nullptr && value[0] != 0 && std::strcmp(value, "0") != 0;
}

// `normal`, or `small` under SmallRun().
inline int SmallOr(int normal, int small) { return SmallRun() ? small : normal; }

}  // namespace mvg::test
