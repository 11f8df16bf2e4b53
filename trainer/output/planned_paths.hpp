// Planned paths as a planner wrote them (tools/examples/planner_stub
// --plans-out): format 1, one CSV row per pose of each path found, in
// driving order. Read for the report's hazard map; validated on load.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace r2d {

struct PlannedPath {
  long long plan = 0;     // the planner's count of plans made when it found this one
  int64_t map_utime = 0;  // us, the map it was planned on
  std::vector<std::array<double, 3>> poses;  // x, y (m), heading (rad)
};

// Throws std::runtime_error naming the file and line when it cannot be read
// or is not format 1 (header, column names, five finite numbers a row, a
// plan's rows together).
std::vector<PlannedPath> read_planned_paths(const std::string& path);

}  // namespace r2d
