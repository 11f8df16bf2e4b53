// Reads the status reports out of an LCM log written by r2d-onboard or by
// the real lcm-logger.
#pragma once

#include <r2d/status_t.hpp>
#include <string>
#include <vector>

namespace r2d::test {

// Every status_t on `channel`, in log order; undecodable ones are counted.
std::vector<status_t> read_status_log(const std::string& path, const std::string& channel,
                                      int* undecodable = nullptr);

}  // namespace r2d::test
