// Curvature features against hand-computed values and a brute-force
// transcription of the paper's equations.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "core/kinematics/curvature.hpp"

namespace {

// Eqs. 1-3 of the paper, written out with its indices: phi(i, j), i the
// row, j the column.
double paper_combined(const std::vector<double>& phi, int cols, int i, int j) {
  auto p = [&](int a, int b) { return phi[static_cast<size_t>(a) * cols + b]; };
  const double D = (p(i, j - 1) + p(i, j + 1)) / 2 - p(i, j);
  const double E = (p(i - 1, j) + p(i + 1, j)) / 2 - p(i, j);
  const double F = (-p(i - 1, j - 1) + p(i - 1, j + 1) + p(i + 1, j - 1) - p(i + 1, j + 1)) / 4;
  const double G = (-p(i, j - 1) + p(i, j + 1)) / 2;
  const double H = (p(i - 1, j) - p(i + 1, j)) / 2;
  if (G * G + H * H == 0) return 0;
  const double profile = 2 * (D * G * G + E * H * H + F * G * H) / (G * G + H * H);
  const double planform = -2 * (D * H * H + E * G * G - F * G * H) / (G * G + H * H);
  return profile - planform;
}

}  // namespace

TEST(Curvature, HandComputedNeighbourhood) {
  // z = rows i-1, i, i+1; columns j-1, j, j+1.
  const double z[3][3] = {{0.1, 0.2, 0.4}, {0.0, 0.1, 0.3}, {0.0, 0.0, 0.1}};
  // D = (0 + 0.3)/2 - 0.1 = 0.05; E = (0.2 + 0)/2 - 0.1 = 0; F = (-0.1 + 0.4 + 0 - 0.1)/4 = 0.05;
  // G = (-0 + 0.3)/2 = 0.15; H = (0.2 - 0)/2 = 0.1; G^2 + H^2 = 0.0325.
  // profile = 2 (0.05*0.0225 + 0 + 0.05*0.015) / 0.0325 = 0.11538...
  // planform = -2 (0.05*0.01 + 0 - 0.05*0.015) / 0.0325 = 0.015384...
  const r2d::CurvatureParts c = r2d::curvature_3x3(z);
  EXPECT_NEAR(c.profile, 2 * (0.05 * 0.0225 + 0.05 * 0.015) / 0.0325, 1e-12);
  EXPECT_NEAR(c.planform, -2 * (0.05 * 0.01 - 0.05 * 0.015) / 0.0325, 1e-12);
  EXPECT_NEAR(c.combined, c.profile - c.planform, 1e-15);
  EXPECT_NEAR(c.profile, 0.115384615384615, 1e-12);
  EXPECT_NEAR(c.planform, 0.0153846153846154, 1e-12);
}

TEST(Curvature, FlatAndPlanarFieldsHaveNone) {
  const double flat[3][3] = {{0.2, 0.2, 0.2}, {0.2, 0.2, 0.2}, {0.2, 0.2, 0.2}};
  const auto f = r2d::curvature_3x3(flat);
  EXPECT_EQ(f.profile, 0.0);
  EXPECT_EQ(f.planform, 0.0);
  // A tilted plane: D = E = F = 0, so both vanish although G, H do not.
  double plane[3][3];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) plane[r][c] = 0.3 * c - 0.2 * r;
  }
  const auto p = r2d::curvature_3x3(plane);
  EXPECT_NEAR(p.profile, 0.0, 1e-15);
  EXPECT_NEAR(p.planform, 0.0, 1e-15);
}

TEST(Curvature, LayerMatchesBruteForceAndRespectsValidity) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  const int rows = 17, cols = 23;
  std::vector<double> phi(rows * cols);
  std::vector<float> f(rows * cols);
  std::vector<uint8_t> valid(rows * cols, 1);
  for (size_t k = 0; k < phi.size(); ++k) {
    f[k] = static_cast<float>(u(rng));
    phi[k] = f[k];
  }
  valid[5 * cols + 7] = 0;  // one hole
  std::vector<float> out(rows * cols);
  std::vector<uint8_t> ov(rows * cols);
  r2d::curvature_layer(f.data(), valid.data(), rows, cols, out.data(), ov.data());
  int checked = 0;
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      const bool border = i == 0 || j == 0 || i == rows - 1 || j == cols - 1;
      const bool near_hole = std::abs(i - 5) <= 1 && std::abs(j - 7) <= 1;
      ASSERT_EQ(ov[i * cols + j], (border || near_hole) ? 0 : 1) << i << "," << j;
      if (!ov[i * cols + j]) continue;
      EXPECT_NEAR(out[i * cols + j], paper_combined(phi, cols, i, j),
                  1e-5 * (1 + std::fabs(paper_combined(phi, cols, i, j))));
      ++checked;
    }
  }
  EXPECT_EQ(checked, (rows - 2) * (cols - 2) - 9);
}
