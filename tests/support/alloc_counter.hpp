// Counts global operator new calls while armed, to prove that a code path
// allocates nothing. Link alloc_counter.cpp into the test that uses it.
#pragma once

#include <cstdint>

namespace r2d::test {

void arm_alloc_counter();
// Disarms and returns the allocations seen since arm_alloc_counter().
int64_t disarm_alloc_counter();

}  // namespace r2d::test
