// libFuzzer's entry point for one target, chosen at build time.
#include <cstddef>
#include <cstdint>

int R2D_FUZZ_ENTRY(const uint8_t* data, size_t size);

// Runs the target once on an empty input before fuzzing starts, so that a
// target's one-off set-up (the query target maps a few seconds of log) is
// not timed as if it were one input.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const uint8_t none = 0;
  R2D_FUZZ_ENTRY(&none, 0);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return R2D_FUZZ_ENTRY(data, size);
}
