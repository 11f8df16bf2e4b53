#include "curvature.hpp"

namespace r2d {

CurvatureParts curvature_3x3(const double z[3][3]) {
  const double c = z[1][1];
  const double D = 0.5 * (z[1][0] + z[1][2]) - c;
  const double E = 0.5 * (z[0][1] + z[2][1]) - c;
  const double F = 0.25 * (-z[0][0] + z[0][2] + z[2][0] - z[2][2]);
  const double G = 0.5 * (-z[1][0] + z[1][2]);
  const double H = 0.5 * (z[0][1] - z[2][1]);
  const double gh = G * G + H * H;
  if (gh == 0.0) return {0.0, 0.0, 0.0};
  const double profile = 2.0 * (D * G * G + E * H * H + F * G * H) / gh;
  const double planform = -2.0 * (D * H * H + E * G * G - F * G * H) / gh;
  return {profile, planform, profile - planform};
}

void curvature_layer(const float* field, const uint8_t* valid, int rows, int cols, float* out,
                     uint8_t* out_valid) {
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      const int k = i * cols + j;
      out[k] = 0.f;
      out_valid[k] = 0;
      if (i == 0 || j == 0 || i == rows - 1 || j == cols - 1) continue;
      double z[3][3];
      bool ok = true;
      for (int di = -1; di <= 1 && ok; ++di) {
        for (int dj = -1; dj <= 1; ++dj) {
          const int q = (i + di) * cols + (j + dj);
          if (!valid[q]) {
            ok = false;
            break;
          }
          z[di + 1][dj + 1] = field[q];
        }
      }
      if (!ok) continue;
      out[k] = static_cast<float>(curvature_3x3(z).combined);
      out_valid[k] = 1;
    }
  }
}

}  // namespace r2d
