// The onboard traversability stage, side by side with what it replaces:
// a 1 000-pose planner query answered from the region (lookup of published
// nodes) against answering each pose from scratch (RigidPredictor + R2dTte
// per pose); the region refresh from scratch against a refresh after the
// rover moved 10 cm (what stays in view is reused). Terrain: the tests'
// fractal relief with a shadow; model: a fitted posterior of the trained
// models' size (R = 2 latent functions, m = 64 inducing inputs).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <r2d/pose_query_t.hpp>
#include <vector>

#include "core/experience/experience_memory.hpp"
#include "core/experience_recorder.hpp"
#include "core/kinematics/rigid_predictor.hpp"
#include "core/kinematics/tip_over.hpp"
#include "core/r2d_tte.hpp"
#include "io/log_reader.hpp"
#include "io/onboard_process.hpp"
#include "io/traversability_service.hpp"
#include "release_main.hpp"
#include "support/default_config.hpp"
#include "support/fractal_terrain.hpp"
#include "support/log_reader.hpp"
#include "support/pose_query.hpp"
#include "support/small_model.hpp"
#include "synth_log.hpp"

namespace {

constexpr auto& cfg = r2d::test::default_config;

struct Fixture {
  r2d::ElevationGrid grid = r2d::test::fractal_terrain(cfg());
  r2d::ElevationGrid refined = r2d::test::fractal_terrain(cfg(), 0.0603);  // as after new depth
  r2d::R2dModel model = r2d::test::small_model(1, cfg(), 64);              // m as trained, R = 2
  // The same with an experience kernel: the process also takes in and
  // conditions on the rover's own experience.
  // Its kernel's reach as r2d-train learns it on the train preset (0.16 m,
  // 0.66 rad; README, issue 12 study).
  r2d::R2dModel with_experience = [] {
    r2d::R2dModel m = r2d::test::small_model(1, cfg(), 64, r2d::R2dInputSet::kPaper, true);
    m.experience.length_xy = 0.16;
    m.experience.length_yaw = 0.66;
    return m;
  }();
  // The same whose kernel carries the map's σ under the wheels (gains of
  // the order r2d-train learns on the train preset), so that each published
  // pose also propagates its wheels' uncertainty.
  r2d::R2dModel with_sigma = [] {
    r2d::R2dModel m = r2d::test::small_model(1, cfg(), 64);
    for (auto& k : m.rigid.params.kernel) {
      k.map_gain = 0.5;
      k.footprint_gain = 5;
    }
    return m;
  }();
  // A model that also takes the appearance descriptors (the colour under
  // the wheels and the chassis): the region computes them at every
  // published node, every refresh. Their scales are the spreads the train
  // preset's states show (r2d-train export, 2026-12-22: r_rel 0.0025, g_rel
  // 0.0012, e 0.027, texture_rel 0.25), which set how far a node's inputs
  // may move before R2D-TTE is evaluated there again.
  r2d::R2dModel with_appearance = [] {
    r2d::Config c = cfg();
    c.model_inputs = "appearance";
    r2d::R2dModel m = r2d::test::small_model(1, c, 64, r2d::R2dInputSet::kAppearance);
    const double spread[r2d::kAppearancePerArea] = {0.0025, 0.0012, 0.027, 0.25};
    for (int k = 0; k < r2d::kAppearanceDescriptors; ++k)
      m.scaling[r2d::kR2dPaperInputs + k].scale = spread[k % r2d::kAppearancePerArea];
    return m;
  }();
  // The experience model that also learnt experience by appearance (the
  // descriptors' units as with_appearance's scales): the recorder takes
  // each driven state into the appearance store too, and the region
  // computes the descriptors at every published node to condition it.
  r2d::R2dModel with_appearance_experience = [] {
    r2d::R2dModel m = r2d::test::small_model(1, cfg(), 64, r2d::R2dInputSet::kPaper, true);
    m.experience.length_xy = 0.16;
    m.experience.length_yaw = 0.66;
    m.has_appearance_experience = true;
    const double spread[r2d::kAppearancePerArea] = {0.0025, 0.0012, 0.027, 0.25};
    for (int k = 0; k < r2d::kAppearanceDescriptors; ++k)
      m.appearance_experience.scale[k] = spread[k % r2d::kAppearancePerArea];
    return m;
  }();
  std::vector<r2d::query_pose_t> poses;
  std::vector<uint8_t> query;
  Fixture() {
    for (int i = 0; i < cfg().onboard.max_query_poses; ++i)
      poses.push_back({1.0 + 0.003 * i, -1.5 + 0.0029 * i, 0.0063 * i});
    query = r2d::test::encode_pose_query(1, poses);
  }
};

const Fixture& fx() {
  static const Fixture f;
  return f;
}

r2d::PoseSample pose_at(double x) {
  r2d::PoseSample p{};
  p.utime = 1;
  p.position[0] = x;
  p.orientation[0] = 1;
  return p;
}

void BM_PoseQuery1000(benchmark::State& state) {
  r2d::TraversabilityService s(cfg(), &fx().model);
  s.refresh(fx().grid, pose_at(0), 1, false);
  bool reply = false;
  for (auto _ : state) {
    benchmark::DoNotOptimize(s.handle_query(fx().query.data(), fx().query.size(), 2, &reply));
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(fx().poses.size()));
  state.counters["reply_bytes"] = static_cast<double>(s.reply().size);
}

// The region's part of the query, side by side: the published node nearest
// each pose (what a reply held before interpolation) against the trilinear
// interpolation between the eight nodes around it, and that with each
// answer's tip-over margin and its sigma (what a reply holds now).
enum class Answer { kNearest, kInterpolated, kInterpolatedWithTipOver };
template <Answer kAnswer>
void BM_RegionAnswer1000(benchmark::State& state) {
  r2d::TraversabilityService s(cfg(), &fx().model);
  s.refresh(fx().grid, pose_at(0), 1, false);
  const r2d::TraversabilityRegion& reg = s.region();
  r2d::NodeEstimate e;
  for (auto _ : state) {
    for (const auto& q : fx().poses) {
      r2d::PoseGeometry geom;
      if (kAnswer == Answer::kNearest)
        reg.lookup(q.x, q.y, q.heading, &e);
      else
        reg.interpolate(q.x, q.y, q.heading, &e, &geom);
      benchmark::DoNotOptimize(e.deform[0]);
      if (kAnswer == Answer::kInterpolatedWithTipOver) {
        const r2d::TipOverEstimate t = r2d::tip_over_estimate(
            cfg().rover, {e.deform[0], e.deform[1], e.deform[2], e.deform[3]},
            {e.deform_sd[0], e.deform_sd[1], e.deform_sd[2], e.deform_sd[3]}, geom.rocker);
        benchmark::DoNotOptimize(t.sd);
      }
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(fx().poses.size()));
}
void BM_RegionNearestNode1000(benchmark::State& state) {
  BM_RegionAnswer1000<Answer::kNearest>(state);
}
void BM_RegionInterpolated1000(benchmark::State& state) {
  BM_RegionAnswer1000<Answer::kInterpolated>(state);
}
void BM_RegionInterpolatedWithTipOverMargin1000(benchmark::State& state) {
  BM_RegionAnswer1000<Answer::kInterpolatedWithTipOver>(state);
}

// The same 1 000 poses, each predicted on its own: DEM-Kin on the 3 x 3
// neighbourhood's window, Kin-GP-VE there, curvature, R2D-TTE mean + var.
void BM_PoseQueryPerPoseReference(benchmark::State& state) {
  r2d::RigidPredictor pred(cfg(), fx().model.rigid.params);
  r2d::R2dTte tte(fx().model);
  r2d::RigidFeatures rf;
  r2d::R2dPrediction p;
  for (auto _ : state) {
    for (const auto& q : fx().poses) {
      pred.at(fx().grid, q.x, q.y, q.heading, &rf);
      tte.predict(rf, true, &p);
      benchmark::DoNotOptimize(p.deform[0]);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(fx().poses.size()));
}

// What a refresh did, per stage (the last iteration's).
void stage_counters(benchmark::State& state, const r2d::TraversabilityRegion& reg) {
  const r2d::RegionStats& st = reg.last_stats();
  state.counters["cells_taken"] = static_cast<double>(st.cells_taken);
  state.counters["dem_kin_poses"] = static_cast<double>(st.dem_kin);
  state.counters["gp_nodes"] = static_cast<double>(st.gp_full + st.gp_partial + st.gp_none);
  state.counters["r2d_estimated"] = static_cast<double>(st.r2d_estimated);
  state.counters["evaluated"] = static_cast<double>(st.r2d_evaluated);
  state.counters["reused"] = static_cast<double>(st.r2d_reused);
  state.counters["ms_take"] = st.ms_take;
  state.counters["ms_dem_kin"] = st.ms_dem_kin;
  state.counters["ms_kin_gp_ve"] = st.ms_kin_gp_ve;
  state.counters["ms_r2d"] = st.ms_r2d;
}

// Alternating between two maps 0.5 % apart in relief (up to 0.3 mm), as new
// depth refines heights. With the default height tolerance no cell moved
// enough to be taken; with none, every cell is taken and the nodes whose
// inputs moved within reuse_tolerance keep their correction. FromScratch
// invalidates the region each time: everything recomputed and re-evaluated,
// as on the first refresh.
void refresh_after_change(benchmark::State& state, double height_tolerance, bool scratch,
                          bool sigma = false, r2d::WheelContact contact = r2d::WheelContact::kRim) {
  r2d::Config c = cfg();
  c.rover.contact = contact;
  c.traversability.height_tolerance = height_tolerance;
  r2d::TraversabilityService s(c, sigma ? &fx().with_sigma : &fx().model);
  int k = 0;
  for (auto _ : state) {
    if (scratch) s.invalidate();
    benchmark::DoNotOptimize(
        s.refresh((k++ % 2) ? fx().refined : fx().grid, pose_at(0), 1, false).size);
  }
  stage_counters(state, s.region());
}
void BM_RegionRefreshAfterSmallMapChange(benchmark::State& state) {
  refresh_after_change(state, cfg().traversability.height_tolerance, false);
}
void BM_RegionRefreshAfterSmallMapChangeNoHeightTolerance(benchmark::State& state) {
  refresh_after_change(state, 0.0, false);
}
void BM_RegionRefreshFromScratch(benchmark::State& state) {
  refresh_after_change(state, cfg().traversability.height_tolerance, true);
}
void BM_RegionRefreshFromScratchPatch(benchmark::State& state) {
  refresh_after_change(state, cfg().traversability.height_tolerance, true, false,
                       r2d::WheelContact::kPatch);
}
void BM_RegionRefreshFromScratchSigmaModel(benchmark::State& state) {
  refresh_after_change(state, cfg().traversability.height_tolerance, true, true);
}

// The region refreshed from scratch with every node conditioned on the
// rover's experience: sites on every sector of every cell of a 4 m x 4 m
// patch ahead (more than a day's driving there would leave), so each node
// has its full neighbourhood. Side by side with the same refresh without.
void refresh_with_experience(benchmark::State& state, bool experience) {
  r2d::Config c = cfg();
  c.traversability.reuse_tolerance = 0.0;
  r2d::TraversabilityService s(c, &fx().with_experience);
  r2d::ExperienceMemory mem(fx().with_experience.experience, r2d::experience_spec(c),
                            c.map.size_cells * c.map.resolution);
  mem.recenter(0, 0);
  std::array<double, r2d::kExperienceOutputs> r{0.01, -0.01, 0.02, -0.02, 0.1};
  int64_t t = 0;
  for (double y = -2.0; y < 2.0; y += 0.05)
    for (double x = 0.0; x < 4.0; x += 0.05)
      for (int k = 0; k < 8; ++k) mem.add(x, y, k * M_PI / 4, ++t, r);
  int n = 0;
  for (auto _ : state) {
    s.invalidate();
    benchmark::DoNotOptimize(s.refresh((n++ % 2) ? fx().refined : fx().grid, pose_at(0), 1, false,
                                       nullptr, experience ? &mem : nullptr)
                                 .size);
  }
  state.counters["nodes"] = static_cast<double>(s.region().last_stats().r2d_evaluated +
                                                s.region().last_stats().r2d_reused);
  state.counters["conditioned"] = static_cast<double>(s.region().last_stats().conditioned);
  state.counters["sites"] = static_cast<double>(mem.stats().sites);
  state.counters["memory_bytes"] = static_cast<double>(mem.bytes());
}
void BM_RegionRefreshFromScratchExperienceEverywhere(benchmark::State& state) {
  refresh_with_experience(state, true);
}
void BM_RegionRefreshFromScratchNoExperience(benchmark::State& state) {
  refresh_with_experience(state, false);
}

// The rover taking in its experience at 50 Hz poses and encoders: 10 s of
// driving at 0.2 m/s over the fractal terrain (each pose the memory takes
// is predicted from the map and its residual stored). Time per iteration
// is per simulated 10 s, to set against BM_OnboardPipeline10sRefresh1Hz.
void BM_ExperienceTakingIn10sAt50Hz(benchmark::State& state) {
  r2d::ExperienceRecorder rec(cfg(), fx().with_experience, r2d::experience_spec(cfg()));
  int64_t lap = 0;
  for (auto _ : state) {
    for (int i = 0; i < 500; ++i) {
      const int64_t t = (lap * 500 + i) * 20'000 + 1;
      // Back and forth along a 2 m lane, with a slow weave.
      const double s = 0.004 * i;
      r2d::PoseSample p = pose_at(lap % 2 ? 2.0 - s : s);
      p.utime = t;
      p.position[1] = -0.3 + 0.2 * std::sin(0.5 * s + 0.3 * static_cast<double>(lap));
      const double yaw = lap % 2 ? M_PI : 0.0;
      p.orientation[0] = std::cos(0.5 * yaw);
      p.orientation[3] = std::sin(0.5 * yaw);
      r2d::ChassisSample c{t, 0.01, -0.01, 0.0, 7};
      rec.on_pose(p, fx().grid);
      rec.on_chassis(c, fx().grid);
    }
    ++lap;
  }
  state.counters["taken_in"] = static_cast<double>(rec.stats().taken_in);
  state.counters["paired"] = static_cast<double>(rec.stats().paired);
  state.counters["sites"] = static_cast<double>(rec.memory().stats().sites);
  state.counters["bytes"] = static_cast<double>(rec.bytes());
}

// 10 cm further each time, back and forth over 1 m: as when driving.
void BM_RegionRefreshMoving10cm(benchmark::State& state) {
  r2d::TraversabilityService s(cfg(), &fx().model);
  int k = 0;
  s.refresh(fx().grid, pose_at(0), 1, false);
  for (auto _ : state) {
    const int step = k++ % 20;
    const double x = 0.1 * (step < 10 ? step : 20 - step);
    benchmark::DoNotOptimize(s.refresh(fx().grid, pose_at(x), 1, false).size);
  }
  stage_counters(state, s.region());
}

// The whole onboard process on its inputs: 10 s of 30 Hz PNG depth frames
// (640 x 480) and 50 Hz pose and encoders over flat ground, replayed back to
// back (utimes shifted) with the region refreshed at 1 Hz in line. The time
// per simulated second is the share of one core the process needs.
// With colour: the same streams and a raw RGB8 colour frame beside every
// depth frame (30 Hz), as an RGB-D camera's registered colour stream.
struct InputStream {
  std::vector<std::string> channel;
  std::vector<int64_t> stamp;
  std::vector<std::vector<uint8_t>> bytes;
  int64_t span = 0;
  explicit InputStream(bool color = false) {
    r2d::SynthOptions o;
    o.duration_s = 10;
    o.png = true;
    o.color = color;
    const std::string path = "/tmp/r2d-bench-onboard-" + std::to_string(::getpid()) + ".log";
    r2d::write_synthetic_log(cfg(), o, path, true);
    {
      r2d::LogReader log(path);
      r2d::LogEvent ev;
      while (log.next(&ev)) {
        channel.emplace_back(ev.channel);
        stamp.push_back(ev.timestamp);
        bytes.emplace_back(ev.data, ev.data + ev.size);
      }
    }
    std::remove(path.c_str());
    span = stamp.back() - stamp.front() + 20'000;
  }
};

// Each stream is built when a run first asks for it.
const InputStream& input_stream(bool color) {
  if (color) {
    static const InputStream s(true);
    return s;
  }
  static const InputStream s(false);
  return s;
}

// One pipeline run: the model, and what differs from the defaults.
struct Run {
  double refresh_rate = 1.0;
  const r2d::R2dModel* model = nullptr;  // null: fx().model
  bool every_frame = false;
  r2d::WheelContact contact = r2d::WheelContact::kRim;
  bool color = false;
};

void run_pipeline(benchmark::State& state, const Run& run) {
  const r2d::R2dModel& model = run.model ? *run.model : fx().model;
  const bool appearance = model.inputs == r2d::R2dInputSet::kAppearance;
  const bool color = run.color || appearance;
  const InputStream& in = input_stream(color);
  r2d::Config c = cfg();
  if (appearance) c.model_inputs = "appearance";
  c.rover.contact = run.contact;
  c.traversability.refresh_rate = run.refresh_rate;
  if (run.every_frame) c.map.max_fusion_rate = 0;
  r2d::OnboardProcess p(c, r2d::status_t::MODE_REPLAY, nullptr, &model);
  p.start(in.stamp.front());
  // Each run shifts its own copy: a run after another must not start from
  // the utimes that one left.
  std::vector<std::vector<uint8_t>> bytes = in.bytes;
  int64_t lap = 0, frames = 0;
  // Per refresh, on average: what it took and recomputed, and its stages.
  double refreshes = 0, sum[10] = {}, ms_refresh = 0, ms_appearance = 0;
  for (auto _ : state) {
    for (size_t i = 0; i < bytes.size(); ++i) {
      if (lap > 0) r2d::test::shift_message_utime(&bytes[i], in.span);
      const int64_t now = in.stamp[i] + lap * in.span;
      if (p.status_due(now)) p.encode_status(now, false);
      if (p.traversability_due(now)) {
        const auto t0 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(p.encode_traversability(now).size);
        ms_refresh +=
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        const r2d::RegionStats& st = p.traversability().region().last_stats();
        ++refreshes;
        sum[0] += static_cast<double>(st.cells_taken);
        sum[1] += static_cast<double>(st.dem_kin);
        sum[2] += static_cast<double>(st.gp_full + st.gp_partial + st.gp_none);
        sum[3] += static_cast<double>(st.gp_solves);
        sum[4] += static_cast<double>(st.r2d_estimated);
        sum[5] += static_cast<double>(st.r2d_evaluated);
        sum[6] += st.ms_dem_kin;
        sum[7] += st.ms_kin_gp_ve;
        sum[8] += st.ms_r2d;
        sum[9] += st.ms_take;
        ms_appearance += st.ms_appearance;
      }
      p.handle(in.channel[i].c_str(), bytes[i].data(), bytes[i].size(), now);
    }
    ++lap;
  }
  frames = p.frames_fused();
  if (color) state.counters["color_fused"] = static_cast<double>(p.color_frames_fused());
  if (appearance || model.has_appearance_experience)
    state.counters["ms_appearance"] = ms_appearance / std::max(1.0, refreshes);
  if (p.experience() != nullptr) {
    state.counters["experience_states"] =
        static_cast<double>(p.experience()->memory().stats().states);
    state.counters["experience_sites"] =
        static_cast<double>(p.experience()->memory().stats().sites);
    state.counters["experience_bytes"] = static_cast<double>(p.experience()->bytes());
    state.counters["conditioned"] =
        static_cast<double>(p.traversability().region().last_stats().conditioned);
    state.counters["conditioned_appearance"] =
        static_cast<double>(p.traversability().region().last_stats().conditioned_appearance);
    if (const r2d::AppearanceMemory* a = p.experience()->appearance())
      state.counters["appearance_prototypes"] = a->stats().prototypes;
  }
  if (refreshes > 0) {
    const char* names[10] = {"cells_taken",   "dem_kin_poses", "gp_nodes",   "gp_solves",
                             "r2d_estimated", "r2d_evaluated", "ms_dem_kin", "ms_kin_gp_ve",
                             "ms_r2d",        "ms_take"};
    for (int k = 0; k < 10; ++k) state.counters[names[k]] = sum[k] / refreshes;
    // The whole refresh, encoding included, as the process pays it.
    state.counters["ms_refresh"] = ms_refresh / refreshes;
  }
  state.counters["sim_s_per_iter"] = static_cast<double>(in.span) * 1e-6;
  state.counters["frames_fused"] = static_cast<double>(frames);
  state.counters["frames_skipped"] = static_cast<double>(p.frames_rate_skipped());
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(in.bytes.size()));
}

void BM_OnboardPipeline10sRefresh1Hz(benchmark::State& state) { run_pipeline(state, Run{}); }
void BM_OnboardPipeline10sRefresh1HzSigmaModel(benchmark::State& state) {
  Run r;
  r.model = &fx().with_sigma;
  run_pipeline(state, r);
}
void BM_OnboardPipeline10sInputsOnly(benchmark::State& state) {
  Run r;
  r.refresh_rate = 0;
  run_pipeline(state, r);
}
// 30 Hz colour beside the 30 Hz depth: what colour adds to the whole process.
void BM_OnboardPipeline10sRefresh1HzColour(benchmark::State& state) {
  Run r;
  r.color = true;
  run_pipeline(state, r);
}
// The same colour with a model that takes the appearance descriptors: what
// they add (against ...Colour, side by side).
void BM_OnboardPipeline10sRefresh1HzColourAppearance(benchmark::State& state) {
  Run r;
  r.model = &fx().with_appearance;
  run_pipeline(state, r);
}
// DEM-Kin's wheel as the flat patch it was before the rim (the baseline).
void BM_OnboardPipeline10sRefresh1HzPatch(benchmark::State& state) {
  Run r;
  r.contact = r2d::WheelContact::kPatch;
  run_pipeline(state, r);
}
// The same with every 30 Hz frame fused (map.max_fusion_rate 0): the
// baseline of the fusion rate.
void BM_OnboardPipeline10sRefresh1HzEveryFrame(benchmark::State& state) {
  Run r;
  r.every_frame = true;
  run_pipeline(state, r);
}
void BM_OnboardPipeline10sInputsOnlyEveryFrame(benchmark::State& state) {
  Run r;
  r.refresh_rate = 0;
  r.every_frame = true;
  run_pipeline(state, r);
}
// Five refreshes a second with the defaults otherwise: each takes in a
// fifth of the change.
void BM_OnboardPipeline10sRefresh5Hz(benchmark::State& state) {
  Run r;
  r.refresh_rate = 5;
  run_pipeline(state, r);
}
// The same laps with the rover's experience taken in and conditioning every
// map: each lap re-drives the last, so from the second lap on the route
// ahead is ground driven before.
void BM_OnboardPipeline10sRefresh1HzExperience(benchmark::State& state) {
  Run r;
  r.model = &fx().with_experience;
  run_pipeline(state, r);
}
// The same with colour, and experience by appearance too (against
// ...Experience with colour, side by side: ...ColourExperience).
void BM_OnboardPipeline10sRefresh1HzColourExperience(benchmark::State& state) {
  Run r;
  r.model = &fx().with_experience;
  r.color = true;
  run_pipeline(state, r);
}
void BM_OnboardPipeline10sRefresh1HzColourAppearanceExperience(benchmark::State& state) {
  Run r;
  r.model = &fx().with_appearance_experience;
  r.color = true;
  run_pipeline(state, r);
}

}  // namespace

BENCHMARK(BM_OnboardPipeline10sRefresh1Hz)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_OnboardPipeline10sRefresh1HzPatch)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_OnboardPipeline10sRefresh1HzColour)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_OnboardPipeline10sRefresh1HzColourAppearance)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK(BM_OnboardPipeline10sRefresh1HzSigmaModel)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_OnboardPipeline10sRefresh5Hz)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_OnboardPipeline10sRefresh1HzExperience)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_OnboardPipeline10sRefresh1HzColourExperience)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK(BM_OnboardPipeline10sRefresh1HzColourAppearanceExperience)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK(BM_OnboardPipeline10sInputsOnly)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_OnboardPipeline10sRefresh1HzEveryFrame)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_OnboardPipeline10sInputsOnlyEveryFrame)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_ExperienceTakingIn10sAt50Hz)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_PoseQuery1000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RegionNearestNode1000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RegionInterpolated1000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RegionInterpolatedWithTipOverMargin1000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PoseQueryPerPoseReference)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RegionRefreshMoving10cm)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_RegionRefreshAfterSmallMapChange)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_RegionRefreshAfterSmallMapChangeNoHeightTolerance)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(3.0);
BENCHMARK(BM_RegionRefreshFromScratch)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_RegionRefreshFromScratchPatch)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_RegionRefreshFromScratchSigmaModel)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_RegionRefreshFromScratchNoExperience)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_RegionRefreshFromScratchExperienceEverywhere)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(3.0);

int main(int argc, char** argv) {
  return r2d::bench::run_release_benchmarks("bench_onboard", argc, argv);
}
