#include "mesh_import.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Core>
#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>

namespace r2d::sim {

MeshRaster rasterise_mesh(const std::string& path, const GridSpec& spec, double dx, double dy,
                          double dz) {
  Assimp::Importer importer;
  const aiScene* scene =
      importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                  aiProcess_PreTransformVertices);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw std::runtime_error(path + ": cannot read mesh: " + importer.GetErrorString());
  }
  MeshRaster out;
  out.height.assign(spec.cells(), -std::numeric_limits<float>::infinity());
  out.covered.assign(spec.cells(), 0);
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;
      Eigen::Vector3d v[3];
      for (int k = 0; k < 3; ++k) {
        const aiVector3D& p = mesh->mVertices[face.mIndices[k]];
        v[k] = Eigen::Vector3d(p.x + dx, p.y + dy, p.z + dz);
      }
      ++out.triangles;
      const double den = (v[1].y() - v[2].y()) * (v[0].x() - v[2].x()) +
                         (v[2].x() - v[1].x()) * (v[0].y() - v[2].y());
      if (std::fabs(den) < 1e-15) continue;  // vertical face: no height of its own
      const double xmin = std::min({v[0].x(), v[1].x(), v[2].x()});
      const double xmax = std::max({v[0].x(), v[1].x(), v[2].x()});
      const double ymin = std::min({v[0].y(), v[1].y(), v[2].y()});
      const double ymax = std::max({v[0].y(), v[1].y(), v[2].y()});
      const int i0 =
          std::max(0, static_cast<int>(std::ceil((xmin - spec.origin_x) / spec.resolution)));
      const int i1 = std::min(
          spec.nx - 1, static_cast<int>(std::floor((xmax - spec.origin_x) / spec.resolution)));
      const int j0 =
          std::max(0, static_cast<int>(std::ceil((ymin - spec.origin_y) / spec.resolution)));
      const int j1 = std::min(
          spec.ny - 1, static_cast<int>(std::floor((ymax - spec.origin_y) / spec.resolution)));
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) {
          const double x = spec.x_of(i), y = spec.y_of(j);
          const double a =
              ((v[1].y() - v[2].y()) * (x - v[2].x()) + (v[2].x() - v[1].x()) * (y - v[2].y())) /
              den;
          const double b =
              ((v[2].y() - v[0].y()) * (x - v[2].x()) + (v[0].x() - v[2].x()) * (y - v[2].y())) /
              den;
          const double c = 1 - a - b;
          const double eps = -1e-9;
          if (a < eps || b < eps || c < eps) continue;
          const double z = a * v[0].z() + b * v[1].z() + c * v[2].z();
          const size_t cell = spec.index(i, j);
          if (z > out.height[cell]) out.height[cell] = static_cast<float>(z);
          out.covered[cell] = 1;
        }
      }
    }
  }
  if (out.triangles == 0) throw std::runtime_error(path + ": mesh holds no triangles");
  out.covered_cells = static_cast<size_t>(std::count(out.covered.begin(), out.covered.end(), 1));
  return out;
}

}  // namespace r2d::sim
