// Terrain snapshot files (.r2dterrain): the true surface and its material,
// for evaluation against what r2d mapped. Versioned, checksummed, written
// atomically; the reader refuses a truncated, corrupt or foreign file.
//
// Layout (little-endian): "R2DTERRN" | u32 version (1) | i32 nx | i32 ny |
// f64 origin_x | f64 origin_y | f64 resolution | f32 height[nx*ny] (row-major,
// row = y index) | u8 material[nx*ny] | u64 FNV-1a of all preceding bytes.
#pragma once

#include <string>

#include "terrain.hpp"

namespace r2d::sim {

struct TerrainSnapshot {
  GridSpec spec;
  std::vector<float> height;
  std::vector<uint8_t> material;
};

TerrainSnapshot snapshot_of(const Terrain& t);
// Throws std::runtime_error; refuses to replace `path` unless force.
void save_terrain(const TerrainSnapshot& s, const std::string& path, bool force);
TerrainSnapshot load_terrain(const std::string& path);

}  // namespace r2d::sim
