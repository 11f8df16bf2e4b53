// Builds the simulated world from a scenario's areas: a base surface
// (procedural, or an imported mesh), a material layout, ripples on sand,
// and rocks - single ones, mostly embedded, and piles, mostly loose.
//
// How deformability shows in the geometry, and where it does not:
//  - loose single rocks are rounder, taller and perched on the surface;
//    stable ones are flatter and half buried - but shapes overlap;
//  - loose piles are heaps of rounded rocks resting on each other; a
//    fraction of piles is cemented (stable) and looks alike, only a little
//    more packed;
//  - sand is smooth with ripples, and ripple crests are softer than troughs;
//    the softness of a sand patch varies smoothly and is not visible;
//  - bedrock is rough at the centimetre scale and stands slightly proud.
#pragma once

#include <memory>

#include "scenario.hpp"
#include "terrain.hpp"

namespace r2d::sim {

struct WorldStats {
  size_t cells = 0;
  size_t cells_by_material[kNumMaterials] = {};
  size_t rocks = 0, loose_rocks = 0, piles = 0, loose_piles = 0;
  size_t mesh_cells = 0;
};

// The world covers every area with a margin of compact soil around them.
std::unique_ptr<Terrain> generate_world(const ScenarioSpec& s, WorldStats* stats = nullptr);

}  // namespace r2d::sim
