#include "map_score.hpp"

#include <algorithm>
#include <cmath>
#include <r2d/sim_truth_t.hpp>
#include <r2d/traversability_map_t.hpp>
#include <stdexcept>
#include <vector>

#include "io/log_reader.hpp"

namespace r2d {

MapScore score_maps(const Config& cfg, const std::string& maps_log, const std::string& truth_log) {
  const auto maps = read_channel<traversability_map_t>(maps_log, cfg.channels.traversability);
  const auto truth = read_channel<sim_truth_t>(truth_log, cfg.channels.truth);
  if (maps.empty()) throw std::runtime_error(maps_log + ": no traversability maps");
  if (truth.empty()) throw std::runtime_error(truth_log + ": no simulator truth");
  MapScore s;
  s.maps = static_cast<long long>(maps.size());
  for (const auto& m : maps) {
    s.age_mean += m.age / static_cast<double>(maps.size());
    s.age_max = std::max(s.age_max, static_cast<double>(m.age));
  }
  s.refreshes_skipped = maps.back().refreshes_skipped;
  std::array<std::array<double, 4>, 2> se{}, in{};
  size_t next = 0;  // maps are in time order: the latest before each sample
  for (const auto& t : truth) {
    while (next < maps.size() && maps[next].utime < t.utime) ++next;
    if (next == 0) continue;
    const traversability_map_t& m = maps[next - 1];
    const long c = std::lround((t.position[0] - m.origin_x) / m.resolution);
    const long r = std::lround((t.position[1] - m.origin_y) / m.resolution);
    if (r < 0 || c < 0 || r >= m.rows || c >= m.cols) continue;
    const double bin = 2 * M_PI / m.nheadings;
    const long h = ((std::lround(t.heading / bin) % m.nheadings) + m.nheadings) % m.nheadings;
    const size_t k = (static_cast<size_t>(h) * m.rows + r) * m.cols + c;
    if (m.roll[k] == -32768) continue;
    const double want[4] = {t.roll, t.pitch, t.bogie_left, t.bogie_right};
    const double rigid[4] = {t.rigid_roll, t.rigid_pitch, t.rigid_bogie_left, t.rigid_bogie_right};
    const int16_t got[4] = {m.roll[k], m.pitch[k], m.bogie_left[k], m.bogie_right[k]};
    const int16_t sd[4] = {m.roll_std[k], m.pitch_std[k], m.bogie_left_std[k],
                           m.bogie_right_std[k]};
    int split = 0;
    for (int a = 0; a < 4; ++a) split |= std::fabs(want[a] - rigid[a]) > 0.1 ? 1 : 0;
    ++s.states[split];
    for (int a = 0; a < 4; ++a) {
      const double e = got[a] * m.angle_scale - want[a];
      se[split][a] += e * e;
      in[split][a] += std::fabs(e) <= sd[a] * m.std_scale ? 1 : 0;
    }
  }
  for (int g = 0; g < 2; ++g)
    for (int a = 0; a < 4; ++a) {
      const double n = static_cast<double>(s.states[g]);
      s.rmse[g][a] = n > 0 ? std::sqrt(se[g][a] / n) : 0;
      s.within_1sd[g][a] = n > 0 ? in[g][a] / n : 0;
    }
  return s;
}

}  // namespace r2d
