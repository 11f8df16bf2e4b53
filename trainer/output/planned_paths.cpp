#include "output/planned_paths.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace r2d {

namespace {

const char* kHeader = "# r2d planned paths, format 1";
const char* kColumns = "plan,map_utime,x,y,heading";

[[noreturn]] void fail(const std::string& path, long long line, const std::string& why) {
  throw std::runtime_error(path + ":" + std::to_string(line) + ": " + why);
}

// Five comma-separated numbers, each parsed whole.
bool parse_row(const std::string& s, std::array<double, 5>* v) {
  std::stringstream in(s);
  std::string field;
  size_t n = 0;
  while (std::getline(in, field, ',')) {
    if (n == v->size() || field.empty()) return false;
    char* end = nullptr;
    (*v)[n] = std::strtod(field.c_str(), &end);
    if (end != field.c_str() + field.size() || !std::isfinite((*v)[n])) return false;
    ++n;
  }
  return n == v->size();
}

}  // namespace

std::vector<PlannedPath> read_planned_paths(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  if (!std::getline(in, line) || line.rfind(kHeader, 0) != 0)
    fail(path, 1, std::string("not a planned-paths file (expected \"") + kHeader + "...\")");
  if (!std::getline(in, line) || line != kColumns)
    fail(path, 2, std::string("expected the columns ") + kColumns);
  std::vector<PlannedPath> out;
  long long n = 2;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::array<double, 5> v{};
    if (!parse_row(line, &v)) fail(path, n, "expected five finite numbers: " + line);
    const long long plan = std::llround(v[0]);
    if (static_cast<double>(plan) != v[0] || plan < 1) fail(path, n, "plan is not a count");
    if (out.empty() || out.back().plan != plan) {
      if (!out.empty() && plan < out.back().plan) fail(path, n, "plans out of order");
      out.push_back(PlannedPath{plan, static_cast<int64_t>(std::llround(v[1])), {}});
    }
    out.back().poses.push_back({v[2], v[3], v[4]});
  }
  return out;
}

}  // namespace r2d
