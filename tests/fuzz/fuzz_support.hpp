// Shared by the fuzz targets: each target is a plain function
// r2d_fuzz_NAME(data, size) so that the same code runs under libFuzzer
// (fuzz_entry.cpp) and, over the committed corpora and regression inputs, in
// the ordinary test suite (test_fuzz_corpora.cpp).
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/config.hpp"

// A broken invariant is a finding: abort so libFuzzer keeps the input.
#define R2D_FUZZ_CHECK(cond)                                                                 \
  do {                                                                                       \
    if (!(cond)) {                                                                           \
      std::fprintf(stderr, "%s:%d: fuzz invariant failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                          \
    }                                                                                        \
  } while (0)

#define R2D_FUZZ_TARGET(name) int r2d_fuzz_##name(const uint8_t* data, size_t size)

namespace r2d::fuzz {

// The shipped default configuration, loaded once.
const Config& config();

// A per-process scratch path in a RAM-backed directory when there is one:
// the file-reading targets hand their input to the real loaders by path.
std::string scratch(const std::string& name);
void write_bytes(const std::string& path, const void* data, size_t size);

// Set by a target when its input went all the way through (decoded,
// validated, loaded): the corpus test checks that the seeds do.
extern int inputs_accepted;

// Prints why an input was refused when R2D_FUZZ_VERBOSE is set (triage).
void say(const char* why);

// Reads little-endian u32 from data[at..], or 0 past the end.
uint32_t u32_at(const uint8_t* data, size_t size, size_t at);

}  // namespace r2d::fuzz
