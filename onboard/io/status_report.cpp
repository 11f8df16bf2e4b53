#include "status_report.hpp"

#include <cmath>

#include "core/rejection.hpp"

namespace r2d {

void print_status_table(const status_t& s, std::FILE* out) {
  std::fprintf(out, "%-14s %9s %9s %9s %7s %10s", "channel", "received", "accepted", "rejected",
               "missed", "reanchored");
  for (int r = 0; r < kNumReasons; ++r)
    std::fprintf(out, "  %s", reason_name(static_cast<Reason>(r)));
  std::fprintf(out, "\n");
  for (const channel_stats_t& c : s.channels) {
    int64_t rej = 0;
    for (int64_t v : c.rejected) rej += v;
    std::fprintf(out, "%-14s %9lld %9lld %9lld %7lld %10lld", c.channel.c_str(),
                 static_cast<long long>(c.received), static_cast<long long>(c.accepted),
                 static_cast<long long>(rej), static_cast<long long>(c.missed),
                 static_cast<long long>(c.reanchored));
    for (int r = 0; r < kNumReasons; ++r) {
      const int w =
          static_cast<int>(std::snprintf(nullptr, 0, "  %s", reason_name(static_cast<Reason>(r))));
      std::fprintf(out, "%*lld", w, static_cast<long long>(c.rejected[r]));
    }
    std::fprintf(out, "\n");
  }
  // Each figure says what it is taken over: the interval is the time since
  // the report before this one (a final report's may hold no run).
  for (int i = 0; i < s.nstages; ++i) {
    const long long runs = s.stage_runs[i], recent = s.stage_interval_runs[i];
    if (s.mode == status_t::MODE_REPLAY) {
      // Replay leaves timings out so that its output is byte-identical.
      std::fprintf(out, "stage %-8s runs %lld since start, %lld since the last report\n",
                   s.stage_name[i].c_str(), runs, recent);
    } else if (recent == 0) {
      std::fprintf(out,
                   "stage %-8s runs %lld since start, none since the last report; last %.3f ms; "
                   "max %.3f ms since start\n",
                   s.stage_name[i].c_str(), runs, s.stage_last_ms[i], s.stage_worst_ms[i]);
    } else {
      std::fprintf(out,
                   "stage %-8s runs %lld since start, %lld since the last report; last %.3f ms; "
                   "max %.3f ms since the last report, %.3f ms since start\n",
                   s.stage_name[i].c_str(), runs, recent, s.stage_last_ms[i], s.stage_max_ms[i],
                   s.stage_worst_ms[i]);
    }
  }
  std::fprintf(
      out,
      "map: %lld frames fused, %lld skipped (map.max_fusion_rate), %lld without a "
      "bracketing pose, %lld superseded, %lld undecodable; %lld cells known\n",
      static_cast<long long>(s.frames_fused), static_cast<long long>(s.frames_rate_skipped),
      static_cast<long long>(s.frames_no_pose), static_cast<long long>(s.frames_superseded),
      static_cast<long long>(s.frames_bad_image), static_cast<long long>(s.map_cells_known));
  if (s.frames_aligned > 0 || s.frames_align_refused > 0)
    std::fprintf(
        out,
        "registration: %lld frames aligned to the map, %lld refused; latest offset dz %.2f "
        "cm, tilt x %.3f deg, tilt y %.3f deg\n",
        static_cast<long long>(s.frames_aligned), static_cast<long long>(s.frames_align_refused),
        100.0 * s.align_dz, static_cast<double>(s.align_tilt_x) * 180 / M_PI,
        static_cast<double>(s.align_tilt_y) * 180 / M_PI);
  if (s.color_frames_fused + s.color_frames_unpaired + s.color_frames_unregistered +
          s.color_frames_bad_image >
      0)
    std::fprintf(out,
                 "colour: %lld frames fused beside their depth frame, %lld unpaired, %lld not "
                 "registered to it, %lld undecodable; %lld cells coloured\n",
                 static_cast<long long>(s.color_frames_fused),
                 static_cast<long long>(s.color_frames_unpaired),
                 static_cast<long long>(s.color_frames_unregistered),
                 static_cast<long long>(s.color_frames_bad_image),
                 static_cast<long long>(s.map_cells_colored));
  if (s.experience_states > 0 || s.experience_sites > 0)
    std::fprintf(out,
                 "experience: %lld states taken in, %d sites held, oldest %.0f s; %.0f %% of the "
                 "latest map's nodes conditioned\n",
                 static_cast<long long>(s.experience_states), s.experience_sites,
                 static_cast<double>(s.experience_age),
                 100.0 * static_cast<double>(s.experience_conditioned));
  std::fprintf(out, "preallocated %lld bytes, queue drops %lld%s\n",
               static_cast<long long>(s.heap_bytes), static_cast<long long>(s.queue_dropped),
               s.shutting_down ? ", final report" : "");
}

}  // namespace r2d
