// Planted signals: a known function of the R2D-TTE inputs added to the
// experienced angles of training and held-out states, so that a study (or a
// test) can check that a learner recovers a signal where one exists and
// leaves the rest alone, and that it learns nothing from pure noise.
//  - bogie: the left bogie gets g = gain * ramp(pitch) * tanh(pitch_curv / s),
//    ramp = clamp((pitch - median) / MAD, 0, 1): zero on the lower half of
//    the training pitches (the part of the state space left alone), smooth
//    in both inputs elsewhere; gain sets its RMS over the training states
//    where it is planted (g != 0). Nothing on roll, pitch or the right bogie.
//  - noise: independent Gaussian noise of the given sigma on every angle of
//    every state (nothing learnable: a fit must stay at Kin-GP-VE).
// The function's constants come from the training states only and are
// applied unchanged to the held-out ones.
#pragma once

#include <string>
#include <vector>

#include "data/log_states.hpp"

namespace r2d {

enum class PlantKind { kNone, kBogie, kNoise };

struct PlantSpec {
  PlantKind kind = PlantKind::kNone;
  double rms = 2.0 * M_PI / 180;  // rad: the bogie signal's RMS where planted, or the noise sigma
  unsigned seed = 1;              // the noise's
};

// "bogie" | "bogie:RMS_DEG" | "noise" | "noise:SIGMA_DEG"; false with a message.
bool parse_plant(const std::string& text, PlantSpec* s, std::string* error);
std::string plant_name(const PlantSpec& s);

struct PlantedFunction {
  PlantSpec spec;
  double pitch_median = 0, pitch_mad = 1, curv_scale = 1, gain = 0;
  long long planted_states = 0;  // training states where g != 0
  // g for one state's inputs (rad); 0 without them.
  double bogie_offset(const ExperienceRecord& r) const;
};

// The constants from the training states (Kin-GP-VE pitch and its curvature).
PlantedFunction planted_function(const std::vector<ExperienceRecord>& train, const PlantSpec& s);

// Adds the signal to r->experienced and records it in r->planted. `stream`
// separates the noise of different logs (same seed, same noise).
void plant(const PlantedFunction& f, std::vector<ExperienceRecord>* recs, unsigned stream);

}  // namespace r2d
