// Human-readable rendering of a status_t, shared by r2d-onboard (at exit)
// and r2d-logtool.
#pragma once

#include <cstdio>
#include <r2d/status_t.hpp>

namespace r2d {

void print_status_table(const status_t& s, std::FILE* out);

}  // namespace r2d
