// Imports a terrain mesh (OBJ, PLY, STL, ... through assimp) as a height
// field: each cell takes the highest surface of the mesh above its centre.
#pragma once

#include <string>
#include <vector>

#include "height_grid.hpp"

namespace r2d::sim {

struct MeshRaster {
  std::vector<float> height;     // per cell of the target grid
  std::vector<uint8_t> covered;  // 1 where the mesh lies over the cell
  size_t covered_cells = 0;
  size_t triangles = 0;
};

// Rasterises the mesh at `path`, translated by (dx, dy, dz), onto `spec`.
// Throws std::runtime_error naming the file if assimp cannot read it or it
// holds no triangles.
MeshRaster rasterise_mesh(const std::string& path, const GridSpec& spec, double dx, double dy,
                          double dz);

}  // namespace r2d::sim
