// Runs every committed seed and every input a fuzzing campaign found
// (tests/fuzz/regressions/TARGET/, one file per finding, named for what it
// broke) through its target in the ordinary build: each finding stays fixed,
// under the sanitizers too.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "fuzz_support.hpp"
#include "targets.hpp"

namespace fs = std::filesystem;

namespace {

struct Target {
  const char* name;
  int (*run)(const uint8_t*, size_t);
};

#define R2D_FUZZ_ENTRY_ROW(name) Target{#name, r2d_fuzz_##name},
const Target kTargets[] = {R2D_FUZZ_TARGET_LIST(R2D_FUZZ_ENTRY_ROW)};
#undef R2D_FUZZ_ENTRY_ROW

int run_dir(const Target& t, const fs::path& dir) {
  if (!fs::is_directory(dir)) return 0;
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    const std::vector<uint8_t> b((std::istreambuf_iterator<char>(in)),
                                 std::istreambuf_iterator<char>());
    SCOPED_TRACE(e.path().string());
    t.run(b.data(), b.size());
    ++n;
  }
  return n;
}

class FuzzCorpus : public ::testing::TestWithParam<Target> {};

TEST_P(FuzzCorpus, SeedsAndFoundInputsRunCleanly) {
  const fs::path root = R2D_SOURCE_DIR "/tests/fuzz";
  const Target& t = GetParam();
  r2d::fuzz::inputs_accepted = 0;
  const int seeds = run_dir(t, root / "corpus" / t.name);
  EXPECT_GE(seeds, 2) << "the seed corpus of " << t.name << " is missing";
  // Seeds that all fail the first check would leave the fuzzer at the door.
  EXPECT_EQ(r2d::fuzz::inputs_accepted, seeds) << "not every seed goes all the way through";
  run_dir(t, root / "regressions" / t.name);
  // The empty input and a single byte reach every target's first check.
  const uint8_t one = 0;
  t.run(&one, 0);
  t.run(&one, 1);
}

INSTANTIATE_TEST_SUITE_P(Targets, FuzzCorpus, ::testing::ValuesIn(kTargets),
                         [](const auto& p) { return std::string(p.param.name); });

}  // namespace
